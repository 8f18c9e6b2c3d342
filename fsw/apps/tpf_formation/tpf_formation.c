/* tpf_formation: TPF-I formation flight software. One program for every spacecraft of
 * the formation; the spacecraft whose id is --leader is the combiner, the others collectors.
 *
 *   tpf_formation --block NAME --interface tpf --id K --count N --rti-hz R --leader L
 *                 --centre x,y,z --slot ID:x,y,z (one per spacecraft)
 *                 [--manoeuvre rotate:AT_S:DURATION_S:ANGLE_DEG]...
 *                 [--manoeuvre reconfigure:AT_S:DURATION_S:x0,y0,z0,...]...
 *                 [--rate TASK:HZ] [tuning and vehicle options below]
 *
 * Option names may be written with '_' for '-' (scenario parameters: `pos_bw: 0.05` gives
 * `--pos_bw 0.05`). Unknown options, missing or malformed values: a message on stderr, return 2.
 *
 * Every RTI (the control period, 1/R s of SCLK):
 *  - attitude: the IRU rate propagates the estimate, the two star trackers (fused by their
 *    information: 1 arcsec across, 8 arcsec about each boresight) correct it;
 *  - time: the leader's formation time is its SCLK since its tick 0. A collector sends a ping
 *    every --sync-s (1 s) and the leader answers with the ping's receive time stamp; from the
 *    four time tags (t1..t4) the collector tracks the leader's clock offset and rate (a
 *    least-squares line through the last 120 round trips) and runs the plan on the leader's
 *    time, so every spacecraft uses one timeline whatever its own clock's offset and drift;
 *  - reference: the plan (tf_gnc.h) at formation time: relative position, velocity and
 *    acceleration (central differences over +-0.5 s), the array angle theta; attitude reference
 *    Rz(theta) for the combiner and Rz(theta + phi) for a collector, phi pointing its body +x
 *    (metrology beam) at its combiner beam port;
 *  - navigation (collector): r = p_self - p_leader, inertial. Fine: optical metrology path
 *    (along the beam, nm) with the beam tracker's bearing (arcsec) to the port, through the
 *    attitude estimate and the lever arms of both spacecraft (the combiner's attitude from its
 *    reference and the attitude error it relays in its pong). Coarse: the S-band acquisition
 *    sensor. A 6-state Kalman filter (position, velocity) with the commanded thrust as input;
 *  - control: collector a = a_ref + wp^2 (r_ref - r) + 2 zp wp (v_ref - v) + integral (wp =
 *    --pos-bw 0.05 rad/s on metrology, --coarse-bw 0.01 on the acquisition sensor) by the 16 thrusters
 *    (minimum-norm allocation of force with zero torque about the centre of mass, plus a
 *    momentum-unloading torque, and a pulse modulator that carries what is below the minimum
 *    impulse bit); every spacecraft: wheel attitude control (PD with rate and acceleration
 *    feed-forward, wa, za), the thrusters' torque fed forward, the wheels' null-space speed held
 *    at +-bias (zero net momentum, no zero crossings);
 *  - status block: mode, step, estimates, references, clock offset (fsw.status.* columns).
 *
 * Modes: 0 waiting (no relative measurement yet), 1 coarse (acquisition sensor), 2 fine
 * (metrology), 3 leader, 4 coasting (no relative measurement for over 2 s: the filter runs on the
 * thrust alone). */
#include "tpf_formation.h"

#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fsw_app.h"
#include "fsw_hal.h"
#include "fsw_math.h" /* <math.h>, with sin, cos, atan2 and exp that give the same bits on PowerPC */
#include "tf_gnc.h"
#include "tpf_rmem.h"

#define UNSET (-1.0e300)

typedef struct {
  const char* block;
  double rti_hz;
  int id;
  tf_plan plan;
  int have_leader, have_centre, slot_given[TF_MAX_SC];
  /* vehicle data (the flight software's copy; defaults by role) */
  double mass, com[3], inertia[3];
  double rcs_arm, rcs_z, thrust, valve_extra_s, min_on_s;
  double wheel_inertia, wheel_max_torque, wheel_bias, wheel_viscous, wheel_coulomb;
  double st_roll_deg;
  double metrology_node[3], port[3], acq_node[3], acq_target[3];
  /* tuning */
  double pos_bw, coarse_bw, pos_zeta, pos_int, int_window, max_integral, att_bw, att_zeta, att_gain, unload_s,
      sync_s;
  double fine_sigma, coarse_range_sigma, coarse_bearing_sigma, kf_q, max_accel, null_gain;
  double sync; /* 1: run on the leader's clock, 0: on the own SCLK */
  double fine; /* 1: use the metrology when it reports, 0: coarse only */
  long timeout_ms;
} config;

static int usage(const char* why, const char* what) {
  fprintf(stderr, "tpf_formation: %s%s%s\n", why, what ? ": " : "", what ? what : "");
  fprintf(stderr,
          "usage: tpf_formation --block NAME --interface tpf --id K --count N --rti-hz R --leader L "
          "--centre x,y,z --slot ID:x,y,z... [--manoeuvre rotate:AT:DUR:DEG]... "
          "[--manoeuvre reconfigure:AT:DUR:x0,y0,z0,...]... [--rate sync:HZ] [tuning options]\n");
  return 2;
}

/* Parses exactly n comma-separated numbers from s (n < 0: as many as there are, up to -n);
 * returns how many, or -1 if malformed. */
static int parse_list(const char* s, double* out, int n) {
  const int cap = n < 0 ? -n : n;
  int k = 0;
  const char* p = s;
  for (;;) {
    char* end;
    double v;
    if (k >= cap) return -1;
    v = strtod(p, &end);
    if (end == p || !isfinite(v)) return -1;
    out[k++] = v;
    if (*end == '\0') break;
    if (*end != ',') return -1;
    p = end + 1;
  }
  if (n >= 0 && k != n) return -1;
  return k;
}

static int parse_number(const char* s, double* out) {
  return parse_list(s, out, 1) == 1;
}

static int parse_int(const char* s, long lo, long hi, int* out) {
  char* end;
  const long v = strtol(s, &end, 10);
  if (end == s || *end != '\0' || v < lo || v > hi) return 0;
  *out = (int)v;
  return 1;
}

/* "rotate:AT:DUR:DEG" or "reconfigure:AT:DUR:x0,y0,z0,..." */
static int parse_manoeuvre(const char* s, tf_manoeuvre* m, int count) {
  double head[2];
  const char* p;
  char num[64];
  int k;
  memset(m, 0, sizeof *m);
  if (strncmp(s, "rotate:", 7) == 0) {
    m->kind = 0;
    p = s + 7;
  } else if (strncmp(s, "reconfigure:", 12) == 0) {
    m->kind = 1;
    p = s + 12;
  } else {
    return 0;
  }
  for (k = 0; k < 2; ++k) {
    const char* c = strchr(p, ':');
    size_t len;
    if (c == NULL) return 0;
    len = (size_t)(c - p);
    if (len == 0 || len >= sizeof num) return 0;
    memcpy(num, p, len);
    num[len] = '\0';
    if (!parse_number(num, &head[k])) return 0;
    p = c + 1;
  }
  m->at_s = head[0];
  m->duration_s = head[1];
  if (!(m->duration_s > 0) || m->at_s < 0) return 0;
  if (m->kind == 0) {
    double deg;
    if (!parse_number(p, &deg)) return 0;
    m->angle_rad = deg * TF_PI / 180.0;
  } else {
    double v[3 * TF_MAX_SC];
    if (count <= 0 || parse_list(p, v, 3 * count) != 3 * count) return 0;
    for (k = 0; k < count; ++k) {
      m->slots[k][0] = v[3 * k];
      m->slots[k][1] = v[3 * k + 1];
      m->slots[k][2] = v[3 * k + 2];
    }
  }
  return 1;
}

typedef struct {
  const char* name;
  size_t offset; /* of a double (or array) in config */
  int n;         /* numbers */
} numeric_option;

#define OPT(name, field, n) \
  { name, offsetof(config, field), n }
static const numeric_option kNumeric[] = {
    OPT("mass-kg", mass, 1),
    OPT("com-m", com, 3),
    OPT("inertia-kg-m2", inertia, 3),
    OPT("rcs-arm-m", rcs_arm, 1),
    OPT("rcs-z-m", rcs_z, 1),
    OPT("thrust-n", thrust, 1),
    OPT("valve-extra-s", valve_extra_s, 1),
    OPT("min-on-s", min_on_s, 1),
    OPT("wheel-inertia-kg-m2", wheel_inertia, 1),
    OPT("wheel-max-torque-n-m", wheel_max_torque, 1),
    OPT("wheel-bias-rad-s", wheel_bias, 1),
    OPT("wheel-viscous-n-m-s", wheel_viscous, 1),
    OPT("wheel-coulomb-n-m", wheel_coulomb, 1),
    OPT("star-tracker-roll-deg", st_roll_deg, 1),
    OPT("metrology-node-m", metrology_node, 3),
    OPT("port-m", port, 3),
    OPT("acquisition-node-m", acq_node, 3),
    OPT("acquisition-target-m", acq_target, 3),
    OPT("pos-bw", pos_bw, 1),
    OPT("pos-zeta", pos_zeta, 1),
    OPT("pos-int", pos_int, 1),
    OPT("coarse-bw", coarse_bw, 1),
    OPT("int-window-m", int_window, 1),
    OPT("max-integral", max_integral, 1),
    OPT("att-bw", att_bw, 1),
    OPT("att-zeta", att_zeta, 1),
    OPT("att-gain", att_gain, 1),
    OPT("unload-s", unload_s, 1),
    OPT("sync-s", sync_s, 1),
    OPT("fine-sigma-m", fine_sigma, 1),
    OPT("coarse-range-sigma-m", coarse_range_sigma, 1),
    OPT("coarse-bearing-sigma-rad", coarse_bearing_sigma, 1),
    OPT("kf-q", kf_q, 1),
    OPT("max-accel", max_accel, 1),
    OPT("null-gain", null_gain, 1),
    OPT("sync", sync, 1),
    OPT("fine", fine, 1),
};
#undef OPT

static void set_default(double* v, double d) {
  if (*v == UNSET) *v = d;
}
static void set_default3(double* v, double x, double y, double z) {
  if (v[0] == UNSET) {
    v[0] = x;
    v[1] = y;
    v[2] = z;
  }
}

static int parse_args(int argc, char** argv, config* c) {
  int i, k, have_id = 0, have_count = 0, have_interface = 0;
  memset(c, 0, sizeof *c);
  for (k = 0; k < (int)(sizeof kNumeric / sizeof kNumeric[0]); ++k) {
    double* v = (double*)(void*)((char*)c + kNumeric[k].offset);
    int j;
    for (j = 0; j < kNumeric[k].n; ++j) v[j] = UNSET;
  }
  c->timeout_ms = 10000;
  c->rti_hz = 0;
  for (i = 1; i < argc; ++i) {
    char name[64];
    const char* a = argv[i];
    const char* v;
    size_t n;
    if (strncmp(a, "--", 2) != 0) return usage("unexpected argument", a);
    n = strlen(a + 2);
    if (n == 0 || n >= sizeof name) return usage("unknown option", a);
    memcpy(name, a + 2, n + 1);
    for (k = 0; name[k] != '\0'; ++k)
      if (name[k] == '_') name[k] = '-';
    if (i + 1 >= argc) return usage("missing value for", a);
    v = argv[++i];
    if (strcmp(name, "block") == 0) {
      c->block = v;
    } else if (strcmp(name, "interface") == 0) {
      if (strcmp(v, "tpf") != 0) return usage("unsupported interface (expected tpf)", v);
      have_interface = 1;
    } else if (strcmp(name, "id") == 0) {
      if (!parse_int(v, 0, TF_MAX_SC - 1, &c->id)) return usage("bad --id", v);
      have_id = 1;
    } else if (strcmp(name, "count") == 0) {
      if (!parse_int(v, 1, TF_MAX_SC, &c->plan.count)) return usage("bad --count (1..16)", v);
      have_count = 1;
    } else if (strcmp(name, "rti-hz") == 0) {
      if (!parse_number(v, &c->rti_hz) || !(c->rti_hz > 0) || c->rti_hz > 1000)
        return usage("bad --rti-hz", v);
    } else if (strcmp(name, "leader") == 0) {
      if (!parse_int(v, 0, TF_MAX_SC - 1, &c->plan.leader)) return usage("bad --leader", v);
      c->have_leader = 1;
    } else if (strcmp(name, "centre") == 0) {
      if (parse_list(v, c->plan.centre, 3) != 3) return usage("bad --centre (x,y,z)", v);
      c->have_centre = 1;
    } else if (strcmp(name, "slot") == 0) {
      char* end;
      const long id = strtol(v, &end, 10);
      double xyz[3];
      if (end == v || *end != ':' || id < 0 || id >= TF_MAX_SC || parse_list(end + 1, xyz, 3) != 3)
        return usage("bad --slot (ID:x,y,z)", v);
      memcpy(c->plan.slots[id], xyz, sizeof xyz);
      c->slot_given[id] = 1;
    } else if (strcmp(name, "manoeuvre") == 0) {
      if (c->plan.nman >= TF_MAX_MAN) return usage("too many manoeuvres", v);
      if (!have_count) return usage("--count must come before --manoeuvre", v);
      if (!parse_manoeuvre(v, &c->plan.man[c->plan.nman], c->plan.count)) return usage("bad --manoeuvre", v);
      ++c->plan.nman;
    } else if (strcmp(name, "rate") == 0) {
      double hz;
      if (strncmp(v, "sync:", 5) != 0 || !parse_number(v + 5, &hz) || !(hz > 0))
        return usage("bad --rate (tasks: sync:HZ)", v);
      c->sync_s = 1.0 / hz;
    } else if (strcmp(name, "timeout-ms") == 0) {
      int t;
      if (!parse_int(v, 1, 3600000, &t)) return usage("bad --timeout-ms", v);
      c->timeout_ms = t;
    } else {
      int found = 0;
      for (k = 0; k < (int)(sizeof kNumeric / sizeof kNumeric[0]); ++k) {
        if (strcmp(name, kNumeric[k].name) != 0) continue;
        if (parse_list(v, (double*)(void*)((char*)c + kNumeric[k].offset), kNumeric[k].n) != kNumeric[k].n)
          return usage("bad value for", a);
        found = 1;
        break;
      }
      if (!found) return usage("unknown option", a);
    }
  }
  if (c->block == NULL) return usage("--block is required", NULL);
  if (!have_interface) return usage("--interface is required", NULL);
  if (!have_id || !have_count) return usage("--id and --count are required", NULL);
  if (c->id >= c->plan.count) return usage("--id must be below --count", NULL);
  if (!(c->rti_hz > 0)) return usage("--rti-hz is required", NULL);
  if (!c->have_leader || !c->have_centre)
    return usage("--leader and --centre are required (the scenario needs a formation: section)", NULL);
  if (c->plan.leader >= c->plan.count) return usage("--leader must be below --count", NULL);
  for (k = 0; k < c->plan.count; ++k)
    if (!c->slot_given[k]) return usage("a --slot is required for every spacecraft id", NULL);

  /* Vehicle data: vehicles/tpf_combiner.yaml for the leader, tpf_collector.yaml otherwise
   * (composite mass, centre of mass and principal inertia summed from the files' parts). */
  if (c->id == c->plan.leader) {
    set_default(&c->mass, 1460);
    set_default3(c->com, 0, 0, 0.16644);
    set_default3(c->inertia, 2255, 2255, 2802);
    set_default(&c->rcs_arm, 1.3);
    set_default(&c->rcs_z, -0.6);
  } else {
    set_default(&c->mass, 1590);
    set_default3(c->com, 0, 0, 0.31950);
    set_default3(c->inertia, 3282, 3282, 4213);
    set_default(&c->rcs_arm, 1.1);
    set_default(&c->rcs_z, -0.5);
  }
  set_default(&c->thrust, 1.0);
  set_default(&c->valve_extra_s, 0.005); /* closing 10 ms - opening 5 ms */
  set_default(&c->min_on_s, 0.0102);     /* 5 mN s / 1 N command (+ rounding margin) + 5 ms */
  set_default(&c->wheel_inertia, 0.08);
  set_default(&c->wheel_max_torque, 0.2);
  set_default(&c->wheel_bias, 100);
  set_default(&c->wheel_viscous, 2.0e-5);
  set_default(&c->wheel_coulomb, 0.005);
  set_default(&c->st_roll_deg, 30);
  set_default3(c->metrology_node, 1.1, 0, 0.3);
  if (c->port[0] == UNSET) {
    /* The combiner's beam port on the collector's side of the array. */
    const double dx = c->plan.slots[c->id][0] - c->plan.slots[c->plan.leader][0];
    tf_v_set(c->port, dx >= 0 ? 1.3 : -1.3, 0, 1.0);
  }
  set_default3(c->acq_node, 0, 0, 0.7);
  set_default3(c->acq_target, 0, 0, 0.8);
  set_default(&c->pos_bw, 0.05);
  set_default(&c->coarse_bw, 0.01);
  set_default(&c->pos_zeta, 0.8);
  set_default(&c->pos_int, 0.2); /* integral gain ki = pos_int * pos_bw^3 */
  set_default(&c->int_window, 0.005);
  set_default(&c->max_integral, 1e-5); /* m/s^2: ~10% of the rotation's peak acceleration */
  set_default(&c->att_bw, 0.08);
  set_default(&c->att_zeta, 0.8);
  set_default(&c->att_gain, 0.02);
  set_default(&c->unload_s, 600);
  if (c->sync_s == 0) c->sync_s = UNSET;
  set_default(&c->sync_s, 1.0);
  set_default(&c->fine_sigma, 5e-4);
  set_default(&c->coarse_range_sigma, 0.15);
  set_default(&c->coarse_bearing_sigma, 0.005);
  set_default(&c->kf_q, 1e-11);
  set_default(&c->max_accel, 4e-4);
  set_default(&c->null_gain, 0.05);
  set_default(&c->sync, 1);
  set_default(&c->fine, 1);
  if (!(c->mass > 0) || !(c->thrust > 0) || !(c->rcs_arm > 0) || !(c->pos_bw > 0) || !(c->coarse_bw > 0) ||
      !(c->att_bw > 0) || !(c->sync_s > 0) || !(c->unload_s > 0) || !(c->fine_sigma > 0) ||
      !(c->coarse_range_sigma > 0))
    return usage("a tuning or vehicle value must be positive", NULL);
  return 0;
}

/* ---- ISC messages (big-endian, as the registers) ---- */
enum { kPing = 1, kPong = 2 };
#define PING_BYTES 8u
#define PONG_BYTES 64u

/* The collector's attitude reference: yaw theta + phi with body +x at the port. */
static double collector_yaw(const config* c, double t) {
  double theta, slots[TF_MAX_SC][3], d[3];
  int started;
  tf_plan_eval(&c->plan, t, &theta, slots, &started);
  tf_v_sub(d, slots[c->id], slots[c->plan.leader]);
  return theta + atan2(c->port[1] - d[1], c->port[0] - d[0]);
}

static double yaw_reference(const config* c, double t) {
  if (c->id == c->plan.leader) {
    double theta, slots[TF_MAX_SC][3];
    int started;
    tf_plan_eval(&c->plan, t, &theta, slots, &started);
    return theta;
  }
  return collector_yaw(c, t);
}

typedef struct {
  uint32_t count;
} counter;

static int fresh(counter* k, uint32_t count) {
  const int f = count != k->count;
  k->count = count;
  return f && count != 0;
}

/* Everything that survives a cycle, in one struct registered with the critical data store
 * (fsw_cds_register): fsw_ack saves it, and a program started on a restored block continues from
 * it (fsw_cds_restore). The filters' parameters come from argv but live in the same structs; they
 * are stored with them. */
typedef struct {
  tf_attitude att;
  tf_kf kf;
  tf_clock clk;
  tf_rcs rcs;
  int64_t epoch_own, epoch_leader, last_ping, prev_sclk, last_fine_sclk, last_meas_sclk, manoeuvre_sclk;
  uint32_t seq[16], ping_seq, isc_rx, isc_tx, fine_used;
  counter k_iru, k_sta, k_stb, k_acq, k_met, k_trk; /* sample counts last seen */
  int started_loop, have_leader_epoch, mode, last_started;
  double integ[3], leader_err[3], accel_prev[3], speed[4];
  double met_path, trk_bearing[3];
  /* command blocks: a wheel command holds until the attitude is known, a thruster's until it fires */
  uint8_t wheels[TPF_WHEELS_SIZE], thr[TPF_THRUSTERS_SIZE];
} tpf_kept;

/* The stored form of tpf_kept (int is 32 bits on every target: host and PowerPC). */
_Static_assert(sizeof(int) == 4, "int members are stored as i32");
#define F(S, m, t) FSW_CDS_FIELD(S, m, t)
static const fsw_cds_field kAttitudeFields[] = {
    F(tf_attitude, q, FSW_CDS_F64),           F(tf_attitude, w, FSW_CDS_F64),
    F(tf_attitude, initialised, FSW_CDS_I32), F(tf_attitude, updates, FSW_CDS_I64),
    F(tf_attitude, gain, FSW_CDS_F64),        F(tf_attitude, mount, FSW_CDS_F64),
    F(tf_attitude, cross_sigma, FSW_CDS_F64), F(tf_attitude, about_sigma, FSW_CDS_F64)};
static const fsw_cds_field kKfFields[] = {F(tf_kf, x, FSW_CDS_F64), F(tf_kf, P, FSW_CDS_F64),
                                          F(tf_kf, initialised, FSW_CDS_I32), F(tf_kf, q_psd, FSW_CDS_F64)};
static const fsw_cds_field kClockFields[] = {
    F(tf_clock, offset_ns, FSW_CDS_F64), F(tf_clock, rate, FSW_CDS_F64),    F(tf_clock, t_ns, FSW_CDS_I64),
    F(tf_clock, rtt_ns, FSW_CDS_I64),    F(tf_clock, samples, FSW_CDS_I32), F(tf_clock, ts, FSW_CDS_I64),
    F(tf_clock, theta, FSW_CDS_F64)};
static const fsw_cds_field kRcsFields[] = {
    F(tf_rcs, arm, FSW_CDS_F64),      F(tf_rcs, z, FSW_CDS_F64),       F(tf_rcs, com, FSW_CDS_F64),
    F(tf_rcs, thrust, FSW_CDS_F64),   F(tf_rcs, extra_s, FSW_CDS_F64), F(tf_rcs, min_on_s, FSW_CDS_F64),
    F(tf_rcs, period_s, FSW_CDS_F64), F(tf_rcs, acc, FSW_CDS_F64),     F(tf_rcs, impulse_total, FSW_CDS_F64)};
static const fsw_cds_field kCounterFields[] = {F(counter, count, FSW_CDS_U32)};
#define C(m) FSW_CDS_STRUCT_FIELD(tpf_kept, m, counter, kCounterFields)
static const fsw_cds_field kKeptFields[] = {FSW_CDS_STRUCT_FIELD(tpf_kept, att, tf_attitude, kAttitudeFields),
                                            FSW_CDS_STRUCT_FIELD(tpf_kept, kf, tf_kf, kKfFields),
                                            FSW_CDS_STRUCT_FIELD(tpf_kept, clk, tf_clock, kClockFields),
                                            FSW_CDS_STRUCT_FIELD(tpf_kept, rcs, tf_rcs, kRcsFields),
                                            F(tpf_kept, epoch_own, FSW_CDS_I64),
                                            F(tpf_kept, epoch_leader, FSW_CDS_I64),
                                            F(tpf_kept, last_ping, FSW_CDS_I64),
                                            F(tpf_kept, prev_sclk, FSW_CDS_I64),
                                            F(tpf_kept, last_fine_sclk, FSW_CDS_I64),
                                            F(tpf_kept, last_meas_sclk, FSW_CDS_I64),
                                            F(tpf_kept, manoeuvre_sclk, FSW_CDS_I64),
                                            F(tpf_kept, seq, FSW_CDS_U32),
                                            F(tpf_kept, ping_seq, FSW_CDS_U32),
                                            F(tpf_kept, isc_rx, FSW_CDS_U32),
                                            F(tpf_kept, isc_tx, FSW_CDS_U32),
                                            F(tpf_kept, fine_used, FSW_CDS_U32),
                                            C(k_iru),
                                            C(k_sta),
                                            C(k_stb),
                                            C(k_acq),
                                            C(k_met),
                                            C(k_trk),
                                            F(tpf_kept, started_loop, FSW_CDS_I32),
                                            F(tpf_kept, have_leader_epoch, FSW_CDS_I32),
                                            F(tpf_kept, mode, FSW_CDS_I32),
                                            F(tpf_kept, last_started, FSW_CDS_I32),
                                            F(tpf_kept, integ, FSW_CDS_F64),
                                            F(tpf_kept, leader_err, FSW_CDS_F64),
                                            F(tpf_kept, accel_prev, FSW_CDS_F64),
                                            F(tpf_kept, speed, FSW_CDS_F64),
                                            F(tpf_kept, met_path, FSW_CDS_F64),
                                            F(tpf_kept, trk_bearing, FSW_CDS_F64),
                                            F(tpf_kept, wheels, FSW_CDS_U8),
                                            F(tpf_kept, thr, FSW_CDS_U8)};
#undef C
#undef F

int tpf_formation_main(int argc, char** argv) {
  config c;
  fsw_hal h;
  char err[256];
  uint8_t img[TPF_RMEM_MAX_BLOCK_SIZE];
  uint8_t status[TPF_STATUS_SIZE];
  uint8_t msg[TPF_RMEM_MBOX_SLOT_BYTES];
  uint32_t irq = 0;
  int rc, j;
  tpf_kept st;
  int is_leader;

  rc = parse_args(argc, argv, &c);
  if (rc != 0) return rc;
  is_leader = c.id == c.plan.leader;

  memset(&st, 0, sizeof st);
  st.trk_bearing[2] = 1;
  tf_att_init(&st.att, c.att_gain, -c.st_roll_deg * TF_PI / 180.0, c.st_roll_deg * TF_PI / 180.0, 1.0, 8.0);
  memset(&st.kf, 0, sizeof st.kf);
  st.kf.q_psd = c.kf_q;
  tf_clock_init(&st.clk);
  memset(&st.rcs, 0, sizeof st.rcs);
  st.rcs.arm = c.rcs_arm;
  st.rcs.z = c.rcs_z;
  tf_v_copy(st.rcs.com, c.com);
  st.rcs.thrust = c.thrust;
  st.rcs.extra_s = c.valve_extra_s;
  st.rcs.min_on_s = c.min_on_s;
  st.rcs.period_s = 1.0 / c.rti_hz;

  if (fsw_open(&h, c.block, TPF_RMEM_LAYOUT_HASH, TPF_RMEM_SIZE, err, sizeof err) != FSW_OK) {
    fprintf(stderr, "tpf_formation: %s\n", err);
    return 1;
  }
  memset(status, 0, sizeof status);
  /* the state as on a cold start, or as it was after the cycle a restored block was saved at */
  if (fsw_cds_register(&h, &st, sizeof st, kKeptFields, sizeof kKeptFields / sizeof kKeptFields[0], err,
                       sizeof err) != FSW_OK ||
      fsw_cds_restore(&h, err, sizeof err) == FSW_ERROR) {
    fprintf(stderr, "tpf_formation: %s\n", err);
    fsw_close(&h);
    return 1;
  }

  for (;;) {
    const int s = fsw_wait_interrupt(&h, (int64_t)c.timeout_ms * 1000000, &irq);
    int64_t sclk, tick, plan_ns;
    double dt, t_plan, w[3], qws[2][4], theta = 0, ref[3] = {0, 0, 0};
    double yaw, yaw_p, yaw_m, yaw_rate, yaw_acc, hw[3], att_err = 0, F_avg[3] = {0, 0, 0};
    double tau_avg[3] = {0, 0, 0}, tau_thr[3] = {0, 0, 0}, fcmd = 0, vref[3] = {0, 0, 0};
    int have[2] = {0, 0}, got_fine = 0, got_coarse = 0, started = 0, met_fresh = 0;
    double z_fine[3], z_coarse[3], R_coarse[3][3];
    if (s == FSW_STOP) break;
    if (s == FSW_TIMEOUT) continue;
    sclk = fsw_sclk_ns(&h);
    tick = fsw_sclk_tick(&h);
    if (!st.started_loop) {
      st.epoch_own = sclk - tick * 1000000; /* SCLK at tick 0 (true time 0) */
      st.prev_sclk = sclk - (int64_t)llround(1e9 / c.rti_hz);
      st.last_ping = sclk - (int64_t)llround(c.sync_s * 1e9);
      st.started_loop = 1;
    }
    dt = (double)(sclk - st.prev_sclk) * 1e-9;
    if (!(dt > 0) || dt > 10.0 / c.rti_hz) dt = 1.0 / c.rti_hz;
    st.prev_sclk = sclk;

    /* ---- ISC: pings (leader), pongs (collector) ---- */
    for (;;) {
      uint32_t from = 0, size = 0;
      int64_t tx = 0, rx = 0;
      if (fsw_isc_receive_at(&h, &from, &tx, &rx, msg, sizeof msg, &size) != FSW_OK) break;
      ++st.isc_rx;
      if (size < 4) continue;
      if (is_leader && fsw_be_get_u32(msg, 0) == kPing && size >= PING_BYTES) {
        uint8_t out[PONG_BYTES];
        double e[3], qr[4], qc[4], qe[4];
        memset(out, 0, sizeof out);
        fsw_be_put_u32(out, 0, kPong);
        fsw_be_put_u32(out, 4, fsw_be_get_u32(msg, 4));
        fsw_be_put_i64(out, 8, tx);  /* t1: the ping's send tag */
        fsw_be_put_i64(out, 16, rx); /* t2: its receive time stamp */
        fsw_be_put_i64(out, 24, st.epoch_own);
        /* The combiner's attitude error (body axes) against its reference. */
        tf_q_yaw(qr, yaw_reference(&c, (double)(sclk - st.epoch_own) * 1e-9));
        tf_q_conj(qc, qr);
        tf_q_mul(qe, qc, st.att.q);
        tf_q_to_rotvec(e, qe);
        fsw_be_put_f64(out, 32, e[0]);
        fsw_be_put_f64(out, 40, e[1]);
        fsw_be_put_f64(out, 48, e[2]);
        if (fsw_isc_send(&h, from, out, PONG_BYTES) == FSW_OK) ++st.isc_tx;
      } else if (!is_leader && fsw_be_get_u32(msg, 0) == kPong && size >= PONG_BYTES &&
                 from == (uint32_t)c.plan.leader) {
        const int64_t t1 = fsw_be_get_i64(msg, 8), t2 = fsw_be_get_i64(msg, 16);
        (void)tf_clock_sample(&st.clk, t1, t2, tx, rx);
        st.epoch_leader = fsw_be_get_i64(msg, 24);
        st.have_leader_epoch = 1;
        st.leader_err[0] = fsw_be_get_f64(msg, 32);
        st.leader_err[1] = fsw_be_get_f64(msg, 40);
        st.leader_err[2] = fsw_be_get_f64(msg, 48);
      }
    }
    if (!is_leader && (sclk - st.last_ping) >= (int64_t)llround(c.sync_s * 1e9)) {
      uint8_t out[PING_BYTES];
      fsw_be_put_u32(out, 0, kPing);
      fsw_be_put_u32(out, 4, ++st.ping_seq);
      if (fsw_isc_send(&h, (uint32_t)c.plan.leader, out, PING_BYTES) == FSW_OK) ++st.isc_tx;
      st.last_ping = sclk;
    }

    /* ---- formation time ---- */
    if (!is_leader && c.sync > 0.5 && st.have_leader_epoch && st.clk.samples >= TF_CLOCK_VALID)
      plan_ns = tf_clock_leader(&st.clk, sclk) - st.epoch_leader;
    else
      plan_ns = sclk - st.epoch_own;
    t_plan = (double)plan_ns * 1e-9;

    /* ---- sensors ---- */
    fsw_read_block(&h, TPF_IRU_OFFSET, TPF_IRU_SIZE, img);
    (void)fresh(&st.k_iru, tpf_iru_count(img));
    if (st.k_iru.count != 0) { /* the latest rate (100 Hz samples, one at every RTI tick) */
      tf_v_set(w, tpf_iru_rate_x(img), tpf_iru_rate_y(img), tpf_iru_rate_z(img));
      tf_att_propagate(&st.att, w, dt);
    }
    fsw_read_block(&h, TPF_STAR_TRACKER_A_OFFSET, TPF_STAR_TRACKER_A_SIZE, img);
    if (fresh(&st.k_sta, tpf_star_tracker_a_count(img))) {
      have[0] = 1;
      qws[0][0] = tpf_star_tracker_a_q_w(img);
      qws[0][1] = tpf_star_tracker_a_q_x(img);
      qws[0][2] = tpf_star_tracker_a_q_y(img);
      qws[0][3] = tpf_star_tracker_a_q_z(img);
    }
    fsw_read_block(&h, TPF_STAR_TRACKER_B_OFFSET, TPF_STAR_TRACKER_B_SIZE, img);
    if (fresh(&st.k_stb, tpf_star_tracker_b_count(img))) {
      have[1] = 1;
      qws[1][0] = tpf_star_tracker_b_q_w(img);
      qws[1][1] = tpf_star_tracker_b_q_x(img);
      qws[1][2] = tpf_star_tracker_b_q_y(img);
      qws[1][3] = tpf_star_tracker_b_q_z(img);
    }
    tf_att_update(&st.att, have, qws);
    fsw_read_block(&h, TPF_WHEEL_TACH_OFFSET, TPF_WHEEL_TACH_SIZE, img);
    if (tpf_wheel_tach_count(img) != 0) {
      st.speed[0] = tpf_wheel_tach_speed_1(img);
      st.speed[1] = tpf_wheel_tach_speed_2(img);
      st.speed[2] = tpf_wheel_tach_speed_3(img);
      st.speed[3] = tpf_wheel_tach_speed_4(img);
    }
    tf_wheel_momentum(st.speed, c.wheel_inertia, hw);

    /* ---- references ---- */
    yaw = yaw_reference(&c, t_plan);
    yaw_p = yaw_reference(&c, t_plan + 0.5);
    yaw_m = yaw_reference(&c, t_plan - 0.5);
    yaw_rate = (tf_wrap(yaw_p - yaw) + tf_wrap(yaw - yaw_m)) / 1.0;
    yaw_acc = (tf_wrap(yaw_p - yaw) - tf_wrap(yaw - yaw_m)) / 0.25;

    if (!is_leader && st.att.initialised) {
      double ref_p[3], ref_m[3], aref[3], th;
      double qL[4], qe[4];
      tf_plan_relative(&c.plan, c.id, t_plan, ref, &theta);
      tf_plan_relative(&c.plan, c.id, t_plan + 0.5, ref_p, &th);
      tf_plan_relative(&c.plan, c.id, t_plan - 0.5, ref_m, &th);
      for (j = 0; j < 3; ++j) {
        vref[j] = (ref_p[j] - ref_m[j]) / 1.0;
        aref[j] = (ref_p[j] - 2 * ref[j] + ref_m[j]) / 0.25;
      }
      /* The combiner's attitude: its reference with the error it relays. */
      {
        double qy[4];
        tf_q_yaw(qy, theta);
        tf_q_from_rotvec(qe, st.leader_err);
        tf_q_mul(qL, qy, qe);
      }

      /* ---- relative measurements ---- */
      fsw_read_block(&h, TPF_METROLOGY_OFFSET, TPF_METROLOGY_SIZE, img);
      met_fresh = fresh(&st.k_met, tpf_metrology_count(img));
      if (met_fresh) st.met_path = tpf_metrology_path(img);
      fsw_read_block(&h, TPF_BEAM_TRACKER_OFFSET, TPF_BEAM_TRACKER_SIZE, img);
      if (fresh(&st.k_trk, tpf_beam_tracker_count(img))) {
        tf_v_set(st.trk_bearing, tpf_beam_tracker_bearing_x(img), tpf_beam_tracker_bearing_y(img),
                 tpf_beam_tracker_bearing_z(img));
        /* Fine: both reported this tick. */
        if (c.fine > 0.5 && met_fresh && st.trk_bearing[2] > 0.5) {
          double rho = st.met_path / st.trk_bearing[2], vN[3], vB[3], d[3], pW[3], nB[3];
          /* Node axes: metrology node z along body +x (euler 0, 90, 0): R_BN = Ry(90 deg). */
          tf_v_scale(vN, st.trk_bearing, rho);
          tf_v_set(vB, vN[2], vN[1], -vN[0]);
          tf_v_add(nB, vB, c.metrology_node);
          tf_q_rot(d, st.att.q, nB); /* collector origin -> port, inertial */
          tf_q_rot(pW, qL, c.port);  /* leader origin -> port */
          tf_v_sub(z_fine, pW, d);   /* p_self - p_leader */
          got_fine = 1;
        }
      }
      fsw_read_block(&h, TPF_ACQUISITION_OFFSET, TPF_ACQUISITION_SIZE, img);
      if (fresh(&st.k_acq, tpf_acquisition_count(img))) {
        double pB[3], d[3], tW[3], u[3], rho, lat;
        int a, b;
        tf_v_set(pB, tpf_acquisition_position_x(img), tpf_acquisition_position_y(img),
                 tpf_acquisition_position_z(img));
        tf_v_add(pB, pB, c.acq_node);
        tf_q_rot(d, st.att.q, pB);
        tf_q_rot(tW, qL, c.acq_target);
        tf_v_sub(z_coarse, tW, d);
        rho = tpf_acquisition_range(img);
        tf_q_rot(u, st.att.q, pB);
        tf_v_scale(u, u, 1.0 / (tf_v_norm(u) > 0 ? tf_v_norm(u) : 1.0));
        lat = rho * c.coarse_bearing_sigma;
        for (a = 0; a < 3; ++a)
          for (b = 0; b < 3; ++b)
            R_coarse[a][b] = c.coarse_range_sigma * c.coarse_range_sigma * u[a] * u[b] +
                             lat * lat * ((a == b ? 1.0 : 0.0) - u[a] * u[b]);
        got_coarse = 1;
      }

      /* ---- navigation ---- */
      if (st.kf.initialised) tf_kf_predict(&st.kf, st.accel_prev, dt);
      if (got_fine) {
        double Rf[3][3] = {{0}};
        const double var = c.fine_sigma * c.fine_sigma;
        Rf[0][0] = Rf[1][1] = Rf[2][2] = var;
        if (!st.kf.initialised || st.mode != 2) {
          /* First fine measurement: start from it, keeping the coarse velocity if any. */
          double v[3];
          tf_v_set(v, st.kf.x[3], st.kf.x[4], st.kf.x[5]);
          if (!st.kf.initialised) tf_v_set(v, 0, 0, 0);
          tf_kf_reset(&st.kf, z_fine, Rf, st.kf.initialised ? 0.005 : 0.01);
          st.kf.x[3] = v[0];
          st.kf.x[4] = v[1];
          st.kf.x[5] = v[2];
        } else {
          (void)tf_kf_update(&st.kf, z_fine, Rf);
        }
        st.mode = 2;
        st.last_fine_sclk = sclk;
        ++st.fine_used;
      } else if (got_coarse && (st.mode != 2 || sclk - st.last_fine_sclk > 2000000000)) {
        if (!st.kf.initialised)
          tf_kf_reset(&st.kf, z_coarse, R_coarse, 0.01);
        else
          (void)tf_kf_update(&st.kf, z_coarse, R_coarse);
        st.mode = 1;
      }

      if (st.kf.initialised && !got_fine && !got_coarse && sclk - st.last_meas_sclk > 2000000000) st.mode = 4;
      if (got_fine || got_coarse) st.last_meas_sclk = sclk;

      /* ---- formation control (thrusters) ---- */
      if (st.kf.initialised) {
        double a[3], F_W[3], F_B[3], tau_unload[3], u[8], on[16], an, ai;
        /* Coarse navigation (metres of noise) gets a lower bandwidth than fine. */
        const double bw = st.mode == 2 ? c.pos_bw : c.coarse_bw;
        const double kp = bw * bw, kd = 2 * c.pos_zeta * bw, ki = kp * bw * c.pos_int;
        double e[3];
        for (j = 0; j < 3; ++j) {
          e[j] = ref[j] - st.kf.x[j];
          a[j] = kp * e[j] + kd * (vref[j] - st.kf.x[3 + j]);
        }
        an = tf_v_norm(a);
        if (an > c.max_accel) tf_v_scale(a, a, c.max_accel / an);
        /* Integral of the position error (thrust scale errors, misalignments): on fine
         * navigation within --int-window-m of the reference only (no wind-up during
         * acquisition), bounded by --max-integral. */
        if (st.mode == 2 && tf_v_norm(e) < c.int_window)
          for (j = 0; j < 3; ++j) st.integ[j] += ki * e[j] * dt;
        ai = tf_v_norm(st.integ);
        if (ai > c.max_integral) tf_v_scale(st.integ, st.integ, c.max_integral / ai);
        tf_v_add(a, a, st.integ);
        tf_v_add(a, a, aref);
        tf_v_scale(F_W, a, c.mass);
        tf_q_irot(F_B, st.att.q, F_W);
        tf_v_scale(tau_unload, hw, -1.0 / c.unload_s);
        tf_v_scale(tau_thr, tau_unload, tf_rcs_allocate(&st.rcs, F_B, tau_unload, u));
        tf_rcs_modulate(&st.rcs, u, on, F_avg, tau_avg);
        fcmd = tf_v_norm(F_avg);
        for (j = 0; j < 16; ++j) {
          if (on[j] <= 0) continue;
          {
            const uint32_t base = 8u + 16u * (uint32_t)j;
            const double width = on[j] - c.valve_extra_s;
            fsw_be_put_u32(st.thr, base, 2u);
            fsw_be_put_u32(st.thr, base + 4u, ++st.seq[j]);
            fsw_be_put_u32(st.thr, base + 8u, (uint32_t)llround(width * 1e6));
          }
        }
        {
          double FW[3];
          tf_q_rot(FW, st.att.q, F_avg);
          tf_v_scale(st.accel_prev, FW, 1.0 / c.mass);
        }
      } else {
        tf_v_set(st.accel_prev, 0, 0, 0);
      }
    } else if (is_leader && st.att.initialised) {
      /* The combiner: unload the wheels with pure thruster torques; no translation control (it
       * is the formation's origin). */
      double zero[3] = {0, 0, 0}, tau_unload[3], u[8], on[16];
      tf_v_scale(tau_unload, hw, -1.0 / c.unload_s);
      tf_v_scale(tau_thr, tau_unload, tf_rcs_allocate(&st.rcs, zero, tau_unload, u));
      tf_rcs_modulate(&st.rcs, u, on, F_avg, tau_avg);
      for (j = 0; j < 16; ++j) {
        if (on[j] <= 0) continue;
        {
          const uint32_t base = 8u + 16u * (uint32_t)j;
          fsw_be_put_u32(st.thr, base, 2u);
          fsw_be_put_u32(st.thr, base + 4u, ++st.seq[j]);
          fsw_be_put_u32(st.thr, base + 8u, (uint32_t)llround((on[j] - c.valve_extra_s) * 1e6));
        }
      }
      st.mode = 3;
    }

    /* ---- attitude control (wheels) ---- */
    if (st.att.initialised) {
      double qr[4], qc[4], qe[4], e[3], wr_W[3], wr_B[3], ar_W[3], ar_B[3], we[3], tau[3], Iw[3], hsum[3];
      double gyro[3], tq[4], null_t;
      const double kp = c.att_bw * c.att_bw, kd = 2 * c.att_zeta * c.att_bw;
      tf_q_yaw(qr, yaw);
      tf_q_conj(qc, qr);
      tf_q_mul(qe, qc, st.att.q);
      tf_q_to_rotvec(e, qe); /* body relative to the reference, ~ body axes */
      att_err = tf_v_norm(e);
      tf_v_set(wr_W, 0, 0, yaw_rate);
      tf_v_set(ar_W, 0, 0, yaw_acc);
      tf_q_irot(wr_B, st.att.q, wr_W);
      tf_q_irot(ar_B, st.att.q, ar_W);
      tf_v_sub(we, st.att.w, wr_B);
      for (j = 0; j < 3; ++j) tau[j] = c.inertia[j] * (-kp * e[j] - kd * we[j] + ar_B[j]);
      /* Gyroscopic terms w x (I w + h) and the torque asked of the thrusters (unloading) fed
       * forward. Not the torque of this period's pulses: the modulator spreads a zero-torque
       * force over pulses of different periods, whose torques average out within a few periods
       * (0.05 arcsec of attitude each); feeding them forward would saturate the wheels. */
      for (j = 0; j < 3; ++j) Iw[j] = c.inertia[j] * st.att.w[j];
      tf_v_add(hsum, Iw, hw);
      tf_v_cross(gyro, st.att.w, hsum);
      for (j = 0; j < 3; ++j) tau[j] += gyro[j] - tau_thr[j];
      /* Null-space speed (zero net momentum): hold (1,-1,1,-1)/2 . speed at 2 bias. */
      null_t = c.null_gain * c.wheel_inertia *
               (2 * c.wheel_bias - 0.5 * (st.speed[0] - st.speed[1] + st.speed[2] - st.speed[3]));
      tf_wheel_commands(tau, null_t, c.wheel_max_torque, tq);
      /* Bearing friction fed forward (the vehicle's viscous and Coulomb figures). */
      for (j = 0; j < 4; ++j) {
        double f = c.wheel_viscous * st.speed[j] + c.wheel_coulomb * tanh(st.speed[j] / 0.01);
        tq[j] += f;
        if (tq[j] > c.wheel_max_torque) tq[j] = c.wheel_max_torque;
        if (tq[j] < -c.wheel_max_torque) tq[j] = -c.wheel_max_torque;
      }
      tpf_wheels_set_rw1_torque(st.wheels, tq[0]);
      tpf_wheels_set_rw2_torque(st.wheels, tq[1]);
      tpf_wheels_set_rw3_torque(st.wheels, tq[2]);
      tpf_wheels_set_rw4_torque(st.wheels, tq[3]);
    }
    fsw_write_block(&h, TPF_WHEELS_OFFSET, TPF_WHEELS_SIZE, st.wheels);
    fsw_write_block(&h, TPF_THRUSTERS_OFFSET, TPF_THRUSTERS_SIZE, st.thr);

    /* ---- status ---- */
    {
      double slots[TF_MAX_SC][3];
      tf_plan_eval(&c.plan, t_plan, &theta, slots, &started);
    }
    tpf_status_set_mode(status, (uint32_t)st.mode);
    tpf_status_set_step(status, (uint32_t)started);
    tpf_status_set_pos_x(status, st.kf.x[0]);
    tpf_status_set_pos_y(status, st.kf.x[1]);
    tpf_status_set_pos_z(status, st.kf.x[2]);
    tpf_status_set_vel_x(status, st.kf.x[3]);
    tpf_status_set_vel_y(status, st.kf.x[4]);
    tpf_status_set_vel_z(status, st.kf.x[5]);
    tpf_status_set_ref_x(status, ref[0]);
    tpf_status_set_ref_y(status, ref[1]);
    tpf_status_set_ref_z(status, ref[2]);
    tpf_status_set_theta(status, theta);
    tpf_status_set_plan_time(status, t_plan);
    tpf_status_set_yaw_ref(status, yaw);
    tpf_status_set_att_err(status, att_err);
    {
      /* The leader's clock against ours (the simulator checks it against the true clocks), and
       * the own-SCLK instant the last manoeuvre started on the formation timeline. */
      const int64_t off = st.clk.samples > 0 ? tf_clock_leader(&st.clk, sclk) - sclk : 0;
      const uint32_t valid = (!is_leader && st.clk.samples >= TF_CLOCK_VALID) ? (1u << c.plan.leader) : 0u;
      int64_t offs[5] = {0, 0, 0, 0, 0};
      if (c.plan.leader < 5) offs[c.plan.leader] = off;
      tpf_status_set_clock_offset_0(status, offs[0]);
      tpf_status_set_clock_offset_1(status, offs[1]);
      tpf_status_set_clock_offset_2(status, offs[2]);
      tpf_status_set_clock_offset_3(status, offs[3]);
      tpf_status_set_clock_offset_4(status, offs[4]);
      tpf_status_set_clock_valid(status, c.plan.leader < 5 ? valid : 0u);
      if (started > st.last_started && started > 0) {
        const double at = c.plan.man[started - 1].at_s;
        st.manoeuvre_sclk = sclk - (int64_t)llround((t_plan - at) * 1e9);
        st.last_started = started;
      }
      tpf_status_set_manoeuvres(status, (uint32_t)st.last_started);
      tpf_status_set_manoeuvre_sclk_ns(status, st.manoeuvre_sclk);
    }
    tpf_status_set_clock_drift_ppm(status, st.clk.rate * 1e6);
    tpf_status_set_sync_rtt(status, st.clk.rtt_ns);
    tpf_status_set_isc_received(status, st.isc_rx);
    tpf_status_set_isc_sent(status, st.isc_tx);
    tpf_status_set_fine_count(status, st.fine_used);
    tpf_status_set_wheel_momentum(status, tf_v_norm(hw));
    tpf_status_set_impulse(status, st.rcs.impulse_total);
    tpf_status_set_thrust(status, fcmd);
    fsw_write_block(&h, TPF_STATUS_OFFSET, TPF_STATUS_SIZE, status);
    fsw_ack(&h);
  }
  fsw_close(&h);
  return 0;
}

FSW_APP_MAIN(tpf_formation_main)
