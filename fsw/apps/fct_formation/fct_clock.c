/* Clock-offset estimation from time-tagged round trips (paper Section IV.A; fct_formation.h).
 *
 * Each accepted round trip is a point (x = the leader's SCLK at its middle, y = the measured
 * offset); the estimate is the weighted least-squares line through them, weights decaying with
 * age (time constant forget_s), kept as running sums re-centred on the newest point (so the
 * numbers stay small and the memory constant). A round trip much longer than the best of the
 * last ones is rejected (a delay burst on either leg makes the offset wrong by half the extra
 * delay); once the line is known, a point far off it is held back and a second one off it the
 * same way is a clock step (the line restarts from the two, keeping the rate). The estimate is
 * valid once the points span min_span_s and the line's standard error, extrapolated horizon_s past
 * the newest point, is below valid_sigma_ns. */
#include <string.h>

#include "fct_formation.h"
#include "fsw_math.h" /* <math.h>, with sin, cos, atan2 and exp that give the same bits on PowerPC */

#define MIN_GATE_NS 1000000    /* round trips up to the best + max(1 ms, best / 2) are used */
#define SIGMA_FLOOR_NS 10000.0 /* the residual scatter is never taken below 10 us */

void fct_clock_init(fct_clock* c, double forget_s, double min_span_s, int64_t step_ns, double horizon_s,
                    double valid_sigma_ns) {
  memset(c, 0, sizeof *c);
  c->forget_s = forget_s;
  c->min_span_s = min_span_s;
  c->step_ns = step_ns;
  c->horizon_s = horizon_s;
  c->valid_sigma_ns = valid_sigma_ns;
}

int64_t fct_clock_offset(const fct_clock* c, int64_t t_ns) {
  if (c->points == 0) return 0;
  return c->ref_off_ns + (int64_t)llround(c->a_ns + c->rate * (double)(t_ns - c->ref_t_ns));
}

static int64_t best_rtt(const fct_clock* c) {
  int i;
  int64_t best = INT64_MAX;
  for (i = 0; i < c->n_rtt; ++i)
    if (c->rtt[i] < best) best = c->rtt[i];
  return best;
}

/* Moves the sums' origin to (t, off) after decaying them to time t. */
static void recentre(fct_clock* c, int64_t t, int64_t off) {
  const double dx = (double)(t - c->ref_t_ns) * 1e-9, dy = (double)(off - c->ref_off_ns);
  const double l = c->forget_s > 0 && dx > 0 ? exp(-dx / c->forget_s) : 1.0;
  const double s0 = c->s0 * l, sx = c->sx * l, sy = c->sy * l;
  c->sxx = (c->sxx * l) - 2 * dx * sx + dx * dx * s0;
  c->sxy = (c->sxy * l) - dx * sy - dy * sx + dx * dy * s0;
  c->syy = (c->syy * l) - 2 * dy * sy + dy * dy * s0;
  c->sx = sx - dx * s0;
  c->sy = sy - dy * s0;
  c->s0 = s0;
  c->ref_t_ns = t;
  c->ref_off_ns = off;
}

static void restart(fct_clock* c) {
  c->s0 = c->sx = c->sy = c->sxx = c->sxy = c->syy = 0;
  c->points = 0;
}

static void add_point(fct_clock* c, int64_t t, int64_t off) {
  if (c->points == 0) {
    c->ref_t_ns = t;
    c->ref_off_ns = off;
    c->first_t_ns = t;
  } else {
    recentre(c, t, off);
  }
  c->s0 += 1; /* the new point is the origin: it adds to s0 only */
  ++c->points;
}

/* The line from the sums (origin = the newest point). */
static void fit(fct_clock* c) {
  const double n = c->s0;
  const double mx = c->sx / n, my = c->sy / n;
  const double cxx = c->sxx - c->sx * mx, cxy = c->sxy - c->sx * my, cyy = c->syy - c->sy * my;
  const double span = (double)(c->ref_t_ns - c->first_t_ns) * 1e-9;
  double s2;
  if (c->points >= 3 && span >= c->min_span_s && cxx > 0) {
    const double b = cxy / cxx; /* ns per s */
    c->rate = b * 1e-9;
    c->have_rate = 1;
    s2 = c->points > 2 && n > 2 ? (cyy - b * cxy) / (n - 2) : 0;
    if (s2 < SIGMA_FLOOR_NS * SIGMA_FLOOR_NS) s2 = SIGMA_FLOOR_NS * SIGMA_FLOOR_NS;
    {
      const double h = c->horizon_s - mx;
      c->sigma_ns = sqrt(s2 * (1 / n + h * h / cxx));
    }
    c->valid = c->sigma_ns <= c->valid_sigma_ns;
  } else {
    /* too short to see the rate: the offset under the last rate known (or none) */
    if (!c->have_rate) c->rate = 0;
    c->valid = c->have_rate && c->was_valid;
  }
  c->a_ns = my - c->rate * 1e9 * mx;
  if (c->valid) c->was_valid = 1;
}

int fct_clock_add(fct_clock* c, int64_t t1, int64_t t2, int64_t t3, int64_t t4) {
  int64_t rtt = (t4 - t1) - (t3 - t2), off = ((t2 - t1) + (t3 - t4)) / 2, t = t1 + (t4 - t1) / 2;
  int64_t best, gate;
  if (rtt < 0) rtt = 0;
  c->last_rtt_ns = rtt;
  /* the best of the last round trips (this one included) sets the gate */
  if (c->n_rtt < FCT_CLOCK_RTTS) {
    c->rtt[c->n_rtt++] = rtt;
  } else {
    memmove(&c->rtt[0], &c->rtt[1], (FCT_CLOCK_RTTS - 1) * sizeof c->rtt[0]);
    c->rtt[FCT_CLOCK_RTTS - 1] = rtt;
  }
  best = best_rtt(c);
  c->best_rtt_ns = best;
  gate = best + (best / 2 > MIN_GATE_NS ? best / 2 : MIN_GATE_NS);
  if (rtt > gate) {
    ++c->rejected;
    return 0;
  }
  /* the line holds round trips much slower than this one (it began in a delay burst): restart */
  if (c->points > 0 && c->fit_max_rtt_ns > gate + MIN_GATE_NS) {
    restart(c);
    c->was_valid = 0;
    c->have_rate = 0;
    c->fit_max_rtt_ns = 0;
  }
  if (c->points > 0 && c->have_rate) {
    const int64_t res = off - fct_clock_offset(c, t);
    const int64_t lim = c->step_ns;
    if (res > lim || res < -lim) {
      const int64_t d = res - c->suspect_res_ns;
      if (c->suspect && d < lim / 2 && d > -lim / 2) {
        /* a second one off the line the same way: the clock stepped; restart from the two,
         * keeping the rate (a step is not drift) */
        restart(c);
        add_point(c, c->suspect_t_ns, c->suspect_off_ns);
        add_point(c, t, off);
        c->fit_max_rtt_ns = rtt;
        c->suspect = 0;
        ++c->steps;
        ++c->used;
        fit(c);
        return 1;
      }
      c->suspect = 1;
      c->suspect_t_ns = t;
      c->suspect_off_ns = off;
      c->suspect_res_ns = res;
      ++c->rejected;
      return 0;
    }
  }
  c->suspect = 0;
  add_point(c, t, off);
  if (rtt > c->fit_max_rtt_ns) c->fit_max_rtt_ns = rtt;
  ++c->used;
  fit(c);
  return 1;
}
