/* The FCT formation program's command line and formation reference (fct_formation.h). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fct_formation.h"
#include "fsw_math.h" /* <math.h>, with sin, cos, atan2 and exp that give the same bits on PowerPC */

#define FCT_PI 3.14159265358979323846

static void defaults(fct_config* c) {
  memset(c, 0, sizeof *c);
  c->id = -1;
  c->count = -1;
  c->leader = -1;
  c->rti_hz = 0;
  c->sync_period_s = 20;
  c->sync_pings = 16;
  c->sync_spacing_s = 0.125;
  c->clock_window_s = 900;
  c->clock_sigma_us = 80;
  c->manoeuvre_lead_s = 15;
  c->mass_kg = 420.45;
  c->thrust_n = 2.0;
  c->min_impulse_n_s = 0.02;
  c->valve_open_s = 0.008;
  c->valve_close_s = 0.012;
  c->arm_m = 0.55;
  c->beacon_m[2] = 3.0;
  c->sensor_arm_m = 0.5;
  c->inertia_kg_m2 = 30;
  c->wheel_max_torque_n_m = 0.1;
  c->pos_bandwidth = 0.15;
  c->pos_damping = 0.9;
  c->pos_ki_ratio = 0.1;
  c->max_accel = 0.005;
  c->max_speed = 0.01;
  c->integral_zone_m = 0.02;
  c->deadband_m = 0;
  c->est_alpha = 0.25;
  c->est_beta = 0.005;
  c->att_bandwidth = 0.5;
  c->att_damping = 0.8;
  c->att_filter_gain = 0.3;
  c->att_bias_gain = 0.01;
  c->desat_start_rad_s = 350;
  c->desat_stop_rad_s = 100;
  c->desat_torque_n_m = 0.04;
  c->safe_radius_m = 5.0;
  c->timeout_ms = 10000;
}

static int fail(char* err, size_t len, const char* opt, const char* what) {
  if (err != NULL && len > 0) snprintf(err, len, "%s: %s", opt, what);
  return 2;
}

/* A whole finite decimal number, nothing after it. */
static int parse_num(const char* s, double* out) {
  char* end = NULL;
  double v;
  if (s == NULL || *s == '\0') return 0;
  errno = 0;
  v = strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v)) return 0;
  *out = v;
  return 1;
}

static int parse_int(const char* s, long lo, long hi, long* out) {
  char* end = NULL;
  long v;
  if (s == NULL || *s == '\0') return 0;
  errno = 0;
  v = strtol(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE || v < lo || v > hi) return 0;
  *out = v;
  return 1;
}

/* Comma-separated numbers into out[0..max-1]; returns the count, or -1 if malformed or too many. */
static int parse_list(const char* s, double* out, int max) {
  char buf[64];
  int n = 0;
  const char* p = s;
  if (s == NULL || *s == '\0') return -1;
  for (;;) {
    const char* q = strchr(p, ',');
    size_t len = q != NULL ? (size_t)(q - p) : strlen(p);
    if (len == 0 || len >= sizeof buf || n >= max) return -1;
    memcpy(buf, p, len);
    buf[len] = '\0';
    if (!parse_num(buf, &out[n])) return -1;
    ++n;
    if (q == NULL) break;
    p = q + 1;
  }
  return n;
}

/* Splits s at the first ':' into head (copied, bounded) and returns the rest, or NULL. */
static const char* split(const char* s, char* head, size_t cap) {
  const char* q = strchr(s, ':');
  size_t len;
  if (q == NULL) return NULL;
  len = (size_t)(q - s);
  if (len == 0 || len >= cap) return NULL;
  memcpy(head, s, len);
  head[len] = '\0';
  return q + 1;
}

/* Option names compared with '_' taken as '-'. */
static int opt_is(const char* a, const char* name) {
  for (; *a != '\0' && *name != '\0'; ++a, ++name) {
    const char x = *a == '_' ? '-' : *a;
    if (x != *name) return 0;
  }
  return *a == '\0' && *name == '\0';
}

typedef struct {
  const char* name;
  size_t offset; /* of a double in fct_config */
  double lo, hi; /* accepted range, inclusive */
} num_opt;

static const num_opt kNumOpts[] = {
    {"--sync-period-s", offsetof(fct_config, sync_period_s), 1, 3600},
    {"--sync-spacing-s", offsetof(fct_config, sync_spacing_s), 0.001, 10},
    {"--clock-window-s", offsetof(fct_config, clock_window_s), 1, 1e6},
    {"--clock-sigma-us", offsetof(fct_config, clock_sigma_us), 1, 1e6},
    {"--manoeuvre-lead-s", offsetof(fct_config, manoeuvre_lead_s), 1, 600},
    {"--mass-kg", offsetof(fct_config, mass_kg), 1e-3, 1e6},
    {"--thrust-n", offsetof(fct_config, thrust_n), 1e-6, 1e4},
    {"--min-impulse-n-s", offsetof(fct_config, min_impulse_n_s), 0, 100},
    {"--valve-open-s", offsetof(fct_config, valve_open_s), 0, 1},
    {"--valve-close-s", offsetof(fct_config, valve_close_s), 0, 1},
    {"--arm-m", offsetof(fct_config, arm_m), 1e-3, 10},
    {"--sensor-arm-m", offsetof(fct_config, sensor_arm_m), -10, 10},
    {"--inertia-kg-m2", offsetof(fct_config, inertia_kg_m2), 1e-3, 1e6},
    {"--wheel-max-torque-n-m", offsetof(fct_config, wheel_max_torque_n_m), 1e-6, 100},
    {"--pos-bandwidth", offsetof(fct_config, pos_bandwidth), 1e-4, 5},
    {"--pos-damping", offsetof(fct_config, pos_damping), 0.05, 5},
    {"--pos-ki-ratio", offsetof(fct_config, pos_ki_ratio), 0, 1},
    {"--max-accel", offsetof(fct_config, max_accel), 1e-6, 1},
    {"--deadband-m", offsetof(fct_config, deadband_m), 0, 1},
    {"--max-speed", offsetof(fct_config, max_speed), 1e-5, 1},
    {"--integral-zone-m", offsetof(fct_config, integral_zone_m), 0, 10},
    {"--est-alpha", offsetof(fct_config, est_alpha), 0.001, 1},
    {"--est-beta", offsetof(fct_config, est_beta), 0, 1},
    {"--att-bandwidth", offsetof(fct_config, att_bandwidth), 1e-3, 10},
    {"--att-damping", offsetof(fct_config, att_damping), 0.05, 5},
    {"--att-filter-gain", offsetof(fct_config, att_filter_gain), 0.001, 1},
    {"--att-bias-gain", offsetof(fct_config, att_bias_gain), 0, 1},
    {"--desat-start-rad-s", offsetof(fct_config, desat_start_rad_s), 1, 1e4},
    {"--desat-stop-rad-s", offsetof(fct_config, desat_stop_rad_s), 0, 1e4},
    {"--desat-torque-n-m", offsetof(fct_config, desat_torque_n_m), 0, 10},
    {"--safe-radius-m", offsetof(fct_config, safe_radius_m), 0.1, 100},
};

static int parse_manoeuvre(fct_config* c, const char* v, char* err, size_t len) {
  char kind[16], at_s[32], dur_s[32];
  const char* rest;
  double at, dur;
  fct_manoeuvre* m;
  if (c->n_manoeuvres >= FCT_MAX_MANOEUVRES) return fail(err, len, "--manoeuvre", "too many manoeuvres");
  m = &c->man[c->n_manoeuvres];
  memset(m, 0, sizeof *m);
  rest = split(v, kind, sizeof kind);
  if (rest != NULL) rest = split(rest, at_s, sizeof at_s);
  if (rest != NULL) rest = split(rest, dur_s, sizeof dur_s);
  if (rest == NULL || !parse_num(at_s, &at) || !parse_num(dur_s, &dur))
    return fail(err, len, "--manoeuvre", "expected KIND:AT_S:DURATION_S:...");
  if (at < 0 || at > 1e6 || !(dur > 0) || dur > 1e6)
    return fail(err, len, "--manoeuvre", "AT_S must be >= 0 and DURATION_S > 0");
  m->at_ns = (int64_t)llround(at * 1e9);
  m->duration_ns = (int64_t)llround(dur * 1e9);
  if (strcmp(kind, "rotate") == 0) {
    double a;
    m->kind = FCT_ROTATE;
    if (!parse_num(rest, &a)) return fail(err, len, "--manoeuvre", "rotate: expected ANGLE_DEG");
    m->angle_rad = a * FCT_PI / 180.0;
  } else if (strcmp(kind, "reconfigure") == 0) {
    double v3[FCT_MAX_SC * 3];
    int n = parse_list(rest, v3, FCT_MAX_SC * 3), i;
    m->kind = FCT_RECONFIGURE;
    if (n < 0 || n % 3 != 0 || n == 0)
      return fail(err, len, "--manoeuvre", "reconfigure: expected x,y,z triples, one per robot");
    for (i = 0; i < n / 3; ++i) {
      m->slots[i][0] = v3[3 * i];
      m->slots[i][1] = v3[3 * i + 1];
      m->slots[i][2] = v3[3 * i + 2];
    }
    m->angle_rad = (double)(n / 3); /* the triple count, checked against --count below */
  } else {
    return fail(err, len, "--manoeuvre", "unknown kind (expected rotate or reconfigure)");
  }
  ++c->n_manoeuvres;
  return 0;
}

int fct_parse_args(int argc, char** argv, fct_config* c, char* err, size_t err_len) {
  int i, k;
  unsigned slot_seen = 0;
  int have_centre = 0;
  char msg[160];
  defaults(c);
  if (err != NULL && err_len > 0) err[0] = '\0';
  for (i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : NULL;
    long n;
    size_t j;
    int matched = 0;
    if (strncmp(a, "--", 2) != 0) return fail(err, err_len, a, "unexpected argument");
    if (v == NULL) return fail(err, err_len, a, "missing value");
    ++i;
    if (strcmp(a, "--block") == 0) {
      c->block = v;
    } else if (strcmp(a, "--interface") == 0) {
      if (strcmp(v, "fct_robot") != 0) return fail(err, err_len, a, "only fct_robot is supported");
    } else if (strcmp(a, "--id") == 0) {
      if (!parse_int(v, 0, FCT_MAX_SC - 1, &n)) return fail(err, err_len, a, "expected 0..7");
      c->id = (int)n;
    } else if (strcmp(a, "--count") == 0) {
      if (!parse_int(v, 1, FCT_MAX_SC, &n)) return fail(err, err_len, a, "expected 1..8");
      c->count = (int)n;
    } else if (strcmp(a, "--leader") == 0) {
      if (!parse_int(v, 0, FCT_MAX_SC - 1, &n)) return fail(err, err_len, a, "expected 0..7");
      c->leader = (int)n;
    } else if (strcmp(a, "--rti-hz") == 0) {
      if (!parse_num(v, &c->rti_hz) || !(c->rti_hz >= 1 && c->rti_hz <= 1000))
        return fail(err, err_len, a, "expected a rate in [1, 1000] Hz");
    } else if (strcmp(a, "--centre") == 0) {
      if (parse_list(v, c->centre, 3) != 3) return fail(err, err_len, a, "expected x,y,z");
      have_centre = 1;
    } else if (strcmp(a, "--slot") == 0) {
      char id[16];
      const char* rest = split(v, id, sizeof id);
      double xyz[3];
      if (rest == NULL || !parse_int(id, 0, FCT_MAX_SC - 1, &n) || parse_list(rest, xyz, 3) != 3)
        return fail(err, err_len, a, "expected ID:x,y,z");
      if (slot_seen & (1u << n)) return fail(err, err_len, a, "slot given twice for one robot");
      slot_seen |= 1u << n;
      memcpy(c->slots[n], xyz, sizeof xyz);
    } else if (strcmp(a, "--manoeuvre") == 0) {
      if (parse_manoeuvre(c, v, err, err_len) != 0) return 2;
    } else if (opt_is(a, "--sync-pings")) {
      if (!parse_int(v, 1, 64, &n)) return fail(err, err_len, a, "expected 1..64");
      c->sync_pings = (int)n;
    } else if (opt_is(a, "--timeout-ms")) {
      if (!parse_int(v, 1, 3600000, &n)) return fail(err, err_len, a, "expected 1..3600000");
      c->timeout_ms = n;
    } else if (strcmp(a, "--rate") == 0) {
      /* fsw.rates_hz from the scenario (TASK:HZ): accepted; the loops run at the RTI */
      char task[32];
      const char* hz = split(v, task, sizeof task);
      double x;
      if (hz == NULL || !parse_num(hz, &x) || !(x > 0)) return fail(err, err_len, a, "expected TASK:HZ");
    } else if (opt_is(a, "--beacon-m")) {
      if (parse_list(v, c->beacon_m, 3) != 3) return fail(err, err_len, a, "expected x,y,z");
    } else {
      for (j = 0; j < sizeof kNumOpts / sizeof kNumOpts[0]; ++j) {
        if (opt_is(a, kNumOpts[j].name)) {
          double x;
          if (!parse_num(v, &x) || x < kNumOpts[j].lo || x > kNumOpts[j].hi) {
            snprintf(msg, sizeof msg, "expected a number in [%g, %g]", kNumOpts[j].lo, kNumOpts[j].hi);
            return fail(err, err_len, a, msg);
          }
          *(double*)(void*)((char*)c + kNumOpts[j].offset) = x;
          matched = 1;
          break;
        }
      }
      if (!matched) return fail(err, err_len, a, "unknown option");
    }
  }
  if (c->block == NULL) return fail(err, err_len, "--block", "required");
  if (c->id < 0) return fail(err, err_len, "--id", "required");
  if (c->count < 0) return fail(err, err_len, "--count", "required");
  if (c->leader < 0) return fail(err, err_len, "--leader", "required");
  if (!(c->rti_hz > 0)) return fail(err, err_len, "--rti-hz", "required");
  if (!have_centre) return fail(err, err_len, "--centre", "required");
  if (c->id >= c->count) return fail(err, err_len, "--id", "must be below --count");
  if (c->leader >= c->count) return fail(err, err_len, "--leader", "must be below --count");
  for (k = 0; k < c->count; ++k) {
    if (!(slot_seen & (1u << k))) {
      snprintf(msg, sizeof msg, "missing for robot %d (one --slot per robot)", k);
      return fail(err, err_len, "--slot", msg);
    }
  }
  if (slot_seen >> c->count) return fail(err, err_len, "--slot", "robot id not below --count");
  for (k = 0; k < c->n_manoeuvres; ++k) {
    fct_manoeuvre* m = &c->man[k];
    if (m->kind == FCT_RECONFIGURE) {
      if ((int)m->angle_rad != c->count) {
        snprintf(msg, sizeof msg, "manoeuvre %d: %d triples for %d robots", k + 1, (int)m->angle_rad,
                 c->count);
        return fail(err, err_len, "--manoeuvre", msg);
      }
      m->angle_rad = 0;
    }
    if (k > 0 && m->at_ns < c->man[k - 1].at_ns + c->man[k - 1].duration_ns) {
      snprintf(msg, sizeof msg, "manoeuvre %d starts before manoeuvre %d ends (in time order, no overlap)",
               k + 1, k);
      return fail(err, err_len, "--manoeuvre", msg);
    }
  }
  if (c->desat_stop_rad_s >= c->desat_start_rad_s)
    return fail(err, err_len, "--desat-stop-rad-s", "must be below --desat-start-rad-s");
  if (c->sync_spacing_s * c->sync_pings >= c->sync_period_s / 4)
    return fail(err, err_len, "--sync-spacing-s", "a burst must fit in a quarter of --sync-period-s");
  return 0;
}

/* s(tau) and its derivatives in tau for the manoeuvre profile. */
static void profile(double tau, double* s, double* ds, double* dds) {
  if (tau <= 0) {
    *s = 0;
    *ds = 0;
    *dds = 0;
  } else if (tau >= 1) {
    *s = 1;
    *ds = 0;
    *dds = 0;
  } else {
    *s = 0.5 * (1 - cos(FCT_PI * tau));
    *ds = 0.5 * FCT_PI * sin(FCT_PI * tau);
    *dds = 0.5 * FCT_PI * FCT_PI * cos(FCT_PI * tau);
  }
}

void fct_reference(const fct_config* c, int id, const int64_t* start_ns, const unsigned char* known,
                   int64_t t_ns, fct_ref* out) {
  double th = 0, dth = 0, ddth = 0;
  double sl[2], dsl[2] = {0, 0}, ddsl[2] = {0, 0};
  double prev[2];
  double cs, sn, u[2], w[2];
  int k;
  sl[0] = c->slots[id][0];
  sl[1] = c->slots[id][1];
  prev[0] = sl[0];
  prev[1] = sl[1];
  out->started = 0;
  out->active = 0;
  out->last = -1;
  for (k = 0; k < c->n_manoeuvres; ++k) {
    const fct_manoeuvre* m = &c->man[k];
    double s = 0, ds = 0, dds = 0;
    const double d = (double)m->duration_ns * 1e-9;
    if (known[k] && t_ns >= start_ns[k]) {
      profile((double)(t_ns - start_ns[k]) * 1e-9 / d, &s, &ds, &dds);
      ++out->started;
      out->last = k;
      if (t_ns < start_ns[k] + m->duration_ns) out->active = 1;
    }
    if (m->kind == FCT_ROTATE) {
      th += m->angle_rad * s;
      dth += m->angle_rad * ds / d;
      ddth += m->angle_rad * dds / (d * d);
    } else {
      /* the slot moves by (new - planned previous) s: exactly the plan when every start is known,
       * and no jump when one is not */
      int a;
      for (a = 0; a < 2; ++a) {
        const double delta = m->slots[id][a] - prev[a];
        sl[a] += delta * s;
        dsl[a] += delta * ds / d;
        ddsl[a] += delta * dds / (d * d);
        prev[a] = m->slots[id][a];
      }
    }
  }
  cs = cos(th);
  sn = sin(th);
  out->theta = th;
  out->pos[0] = c->centre[0] + cs * sl[0] - sn * sl[1];
  out->pos[1] = c->centre[1] + sn * sl[0] + cs * sl[1];
  /* r' = R (J th' slot + slot'), r'' = R (-th'^2 slot + 2 th' J slot' + th'' J slot + slot'') */
  u[0] = -dth * sl[1] + dsl[0];
  u[1] = dth * sl[0] + dsl[1];
  out->vel[0] = cs * u[0] - sn * u[1];
  out->vel[1] = sn * u[0] + cs * u[1];
  w[0] = -dth * dth * sl[0] - 2 * dth * dsl[1] - ddth * sl[1] + ddsl[0];
  w[1] = -dth * dth * sl[1] + 2 * dth * dsl[0] + ddth * sl[0] + ddsl[1];
  out->acc[0] = cs * w[0] - sn * w[1];
  out->acc[1] = sn * w[0] + cs * w[1];
}
