/* FCT formation flight software: formation keeping and synchronised manoeuvres of the
 * JPL Formation Control Testbed robots (vehicles/fct_robot.yaml, interfaces/fct_robot.yaml).
 *
 *   fct_formation --block NAME --interface fct_robot --id K --count N --rti-hz R --leader L
 *                 --centre x,y,z --slot ID:x,y,z (one per robot)
 *                 [--manoeuvre rotate:AT_S:DURATION_S:ANGLE_DEG]...
 *                 [--manoeuvre reconfigure:AT_S:DURATION_S:x0,y0,z0,x1,y1,z1,...]...
 *                 [--sync-period-s 20] [tuning options, see fct_parse_args]
 *
 * One entry point (fct_formation_main) for the standalone program and the simulator's thread; the
 * pieces below are exposed so tests can check them without a simulator: the command line
 * (fct_parse_args), the formation reference (fct_reference) and the clock-offset estimator
 * (fct_clock_*). No global or static mutable state anywhere: every piece works on structs the
 * caller owns. */
#ifndef FCT_FORMATION_H
#define FCT_FORMATION_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FCT_MAX_SC 8          /* robots in a formation */
#define FCT_MAX_MANOEUVRES 16 /* manoeuvres in a plan */

int fct_formation_main(int argc, char** argv);

/* ---- The plan and the tuning (the command line) ---- */
enum fct_manoeuvre_kind { FCT_ROTATE = 1, FCT_RECONFIGURE = 2 };

typedef struct {
  int kind;
  int64_t at_ns;               /* start on the leader's SCLK */
  int64_t duration_ns;         /* > 0 */
  double angle_rad;            /* rotate: added to the formation angle (about +z) */
  double slots[FCT_MAX_SC][3]; /* reconfigure: the new slots, by robot id */
} fct_manoeuvre;

typedef struct {
  /* the run */
  const char* block;
  int id, count, leader;
  double rti_hz;
  /* the plan */
  double centre[3];
  double slots[FCT_MAX_SC][3];
  int n_manoeuvres;
  fct_manoeuvre man[FCT_MAX_MANOEUVRES];
  /* clock synchronisation */
  double sync_period_s;    /* round-trip bursts every this (plus two early ones) */
  int sync_pings;          /* round trips per burst */
  double sync_spacing_s;   /* between the round trips of a burst */
  double clock_window_s;   /* round trips are weighted down with this time constant */
  double clock_sigma_us;   /* the estimate is valid once its standard error is below this */
  double manoeuvre_lead_s; /* the leader commands a manoeuvre this long before it starts */
  /* vehicle */
  double mass_kg, thrust_n, min_impulse_n_s, valve_open_s, valve_close_s, arm_m;
  double beacon_m[3], sensor_arm_m; /* room beacon; room-sensor node above the bearing centre */
  double inertia_kg_m2, wheel_max_torque_n_m;
  /* translation */
  double pos_bandwidth, pos_damping, pos_ki_ratio, max_accel, max_speed, integral_zone_m, deadband_m;
  double est_alpha, est_beta;
  /* attitude */
  double att_bandwidth, att_damping, att_filter_gain, att_bias_gain;
  double desat_start_rad_s, desat_stop_rad_s, desat_torque_n_m;
  /* safety */
  double safe_radius_m;
  long timeout_ms;
} fct_config;

/* Parses argv strictly into c (defaults first). Returns 0, or 2 with a message in err (an unknown
 * option, a missing or malformed value, an inconsistent plan). Tuning options may be written with
 * '-' or '_' between words (scenario parameter keys). */
int fct_parse_args(int argc, char** argv, fct_config* c, char* err, size_t err_len);

/* ---- The formation reference ---- */
typedef struct {
  double pos[2], vel[2], acc[2]; /* room frame, m, m/s, m/s^2 */
  double theta;                  /* formation angle, rad */
  int started;                   /* manoeuvres started (known start <= t) */
  int active;                    /* a manoeuvre in progress */
  int last;                      /* index of the last started manoeuvre, -1: none */
} fct_ref;

/* Robot `id`'s reference at time t_ns of its own clock: centre + Rz(theta) slot, theta and the
 * slots moved by each manoeuvre k whose start on this clock is known (known[k]) by the profile
 * s(tau) = (1 - cos(pi tau)) / 2, tau = (t - start[k]) / duration clipped to [0, 1]. A manoeuvre
 * whose start is not known contributes nothing (the robot holds). Velocity and acceleration are
 * the exact derivatives (feed-forward). */
void fct_reference(const fct_config* c, int id, const int64_t* start_ns, const unsigned char* known,
                   int64_t t_ns, fct_ref* out);

/* ---- Clock-offset estimation (one peer) ----
 * Each round trip: the leader's ping leaves at t1 (its SCLK), reaches the peer at t2 (the peer's
 * SCLK), whose reply leaves at t3 and arrives at t4. offset = ((t2 - t1) + (t3 - t4)) / 2,
 * round trip = (t4 - t1) - (t3 - t2). The estimate is a least-squares line (offset and rate)
 * through the accepted round trips, older ones weighted down (fct_clock.c has the details):
 * round trips much longer than the best recent one are rejected (delay bursts), clock steps are
 * detected, and the estimate is valid once its standard error a horizon ahead is small. */
#define FCT_CLOCK_RTTS 64 /* round trips whose best sets the gate */

typedef struct {
  /* parameters */
  double forget_s, min_span_s, horizon_s, valid_sigma_ns;
  int64_t step_ns;
  /* the line: weighted sums about the newest point (x in s, y in ns) */
  double s0, sx, sy, sxx, sxy, syy;
  int points;
  int64_t first_t_ns, ref_t_ns, ref_off_ns;
  double a_ns, rate; /* offset(t) = ref_off + a + rate (t - ref_t), rate in ns per ns */
  double sigma_ns;   /* standard error horizon_s past the newest point */
  int have_rate, valid, was_valid;
  /* the gate */
  int64_t rtt[FCT_CLOCK_RTTS];
  int n_rtt;
  int64_t last_rtt_ns, best_rtt_ns, fit_max_rtt_ns;
  /* a point off the line, waiting for a second one (a step) */
  int suspect;
  int64_t suspect_t_ns, suspect_off_ns, suspect_res_ns;
  uint32_t used, rejected, steps;
} fct_clock;

void fct_clock_init(fct_clock* c, double forget_s, double min_span_s, int64_t step_ns, double horizon_s,
                    double valid_sigma_ns);
/* Adds one round trip; returns 1 if it went into the line. */
int fct_clock_add(fct_clock* c, int64_t t1, int64_t t2, int64_t t3, int64_t t4);
/* The estimated offset (peer SCLK - leader SCLK) at leader SCLK t_ns (valid or not). */
int64_t fct_clock_offset(const fct_clock* c, int64_t t_ns);

#ifdef __cplusplus
}
#endif

#endif /* FCT_FORMATION_H */
