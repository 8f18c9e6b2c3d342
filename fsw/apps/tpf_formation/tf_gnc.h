/* Guidance, navigation and control of tpf_formation (C11, the C library only): small vector,
 * matrix and quaternion helpers, the formation plan (the reference every spacecraft holds), the
 * attitude filter, the relative-navigation Kalman filter, the clock-offset tracker, the
 * thruster allocation with its pulse modulator and the wheel commands. Every function works on
 * the caller's structures: no global or static mutable state (instances run as threads of one
 * process), no clock, no random numbers.
 *
 * Conventions: vectors double[3]; matrices double[3][3] row-major; quaternions [w, x, y, z] of
 * R_WB (a body vector to the inertial frame, v_W = R v_B), Hamilton product; angles in rad,
 * lengths in m, time in s unless the name says ns. */
#ifndef TF_GNC_H
#define TF_GNC_H

#include <stdint.h>

#define TF_PI 3.14159265358979323846
#define TF_MAX_SC 16  /* spacecraft in a formation */
#define TF_MAX_MAN 16 /* manoeuvres in a plan */

/* ---- vectors, matrices, quaternions ---- */
void tf_v_set(double v[3], double x, double y, double z);
void tf_v_copy(double out[3], const double v[3]);
void tf_v_add(double out[3], const double a[3], const double b[3]);
void tf_v_sub(double out[3], const double a[3], const double b[3]);
void tf_v_scale(double out[3], const double a[3], double s);
double tf_v_dot(const double a[3], const double b[3]);
void tf_v_cross(double out[3], const double a[3], const double b[3]);
double tf_v_norm(const double a[3]);
void tf_m_vec(double out[3], double m[3][3], const double v[3]);  /* m v */
void tf_mt_vec(double out[3], double m[3][3], const double v[3]); /* m^T v */
int tf_m_inv(double out[3][3], double m[3][3]);                   /* 0: singular */
void tf_q_mul(double out[4], const double a[4], const double b[4]);
void tf_q_conj(double out[4], const double q[4]);
void tf_q_normalize(double q[4]);
void tf_q_to_m(double m[3][3], const double q[4]);
void tf_q_from_rotvec(double q[4], const double r[3]);
void tf_q_to_rotvec(double r[3], const double q[4]);                 /* shortest rotation (w >= 0) */
void tf_q_rot(double out[3], const double q[4], const double v[3]);  /* R(q) v */
void tf_q_irot(double out[3], const double q[4], const double v[3]); /* R(q)^T v */
void tf_q_yaw(double q[4], double yaw);                              /* Rz(yaw) */
void tf_q_roll(double q[4], double roll);                            /* Rx(roll) */
double tf_wrap(double a);                                            /* to (-pi, pi] */

/* ---- the formation plan ---- */
/* Spacecraft i's reference (its root body's origin) at formation time t is
 * centre + Rz(theta(t)) slot_i(t); theta and the slots start at 0 and the base slots, and each
 * manoeuvre over [at, at + duration) applies s(tau) = (1 - cos(pi tau)) / 2: a rotation adds
 * angle * s to theta, a reconfiguration moves every slot to its new one by s. */
typedef struct {
  int kind; /* 0 rotate, 1 reconfigure */
  double at_s, duration_s;
  double angle_rad;           /* rotate */
  double slots[TF_MAX_SC][3]; /* reconfigure: one per spacecraft id */
} tf_manoeuvre;

typedef struct {
  int count, leader;
  double centre[3];
  double slots[TF_MAX_SC][3];
  int nman;
  tf_manoeuvre man[TF_MAX_MAN];
} tf_plan;

/* theta, every slot at time t, and how many manoeuvres have started by t. */
void tf_plan_eval(const tf_plan* p, double t, double* theta, double slots[TF_MAX_SC][3], int* started);
/* Spacecraft id's reference relative to the leader's, inertial axes: Rz(theta)(slot_id - slot_L). */
void tf_plan_relative(const tf_plan* p, int id, double t, double out[3], double* theta);

/* ---- attitude filter: gyro propagation, two star trackers fused by their information ---- */
typedef struct {
  double q[4]; /* estimate of R_WB */
  double w[3]; /* body rate (last gyro sample), rad/s */
  int initialised;
  int64_t updates;                 /* a fixed width: the state is stored the same from every build */
  double gain;                     /* correction per star-tracker update (0..1) */
  double mount[2][4];              /* q_BS of tracker A and B */
  double cross_sigma, about_sigma; /* relative weights (any unit) */
} tf_attitude;

void tf_att_init(tf_attitude* a, double gain, double roll_a, double roll_b, double cross_sigma,
                 double about_sigma);
void tf_att_propagate(tf_attitude* a, const double w[3], double dt);
/* have[k]: tracker k (0 A, 1 B) has a new sample q_ws[k] (q_WS [w, x, y, z]). */
void tf_att_update(tf_attitude* a, const int have[2], double q_ws[2][4]);

/* ---- relative navigation: r = p_self - p_leader and its rate, inertial axes ---- */
typedef struct {
  double x[6];
  double P[6][6];
  int initialised;
  double q_psd; /* acceleration noise PSD, m^2/s^3 */
} tf_kf;

void tf_kf_reset(tf_kf* k, const double r[3], double Rm[3][3], double sigma_v);
void tf_kf_predict(tf_kf* k, const double accel[3], double dt);
/* A position measurement z of covariance Rm; returns the normalised innovation squared. */
double tf_kf_update(tf_kf* k, const double z[3], double Rm[3][3]);

/* ---- clock offset to the leader (leader SCLK - own SCLK) from time-tagged round trips ---- */
/* Each round trip gives theta = ((t2 - t1) + (t3 - t4)) / 2 (symmetric link delay assumed); the
 * estimate is a least-squares line (offset and rate) through the last TF_CLOCK_WINDOW samples,
 * the offset alone (their mean) while there are fewer than TF_CLOCK_MIN_RATE. */
#define TF_CLOCK_WINDOW 120
#define TF_CLOCK_MIN_RATE 30
#define TF_CLOCK_VALID 10 /* samples before the estimate is used */
typedef struct {
  double offset_ns; /* at own SCLK t_ns */
  double rate;      /* d offset / d own time (dimensionless) */
  int64_t t_ns;     /* own SCLK of the last sample */
  int64_t rtt_ns;   /* last round trip less the leader's turnaround */
  int samples;      /* accepted so far */
  int64_t ts[TF_CLOCK_WINDOW];
  double theta[TF_CLOCK_WINDOW];
} tf_clock;

void tf_clock_init(tf_clock* c);
/* t1: ping sent (own SCLK), t2: ping received (leader), t3: pong sent (leader), t4: pong received
 * (own). Returns 0 if the sample is refused (negative or over 2 s round trip, time not moving on). */
int tf_clock_sample(tf_clock* c, int64_t t1, int64_t t2, int64_t t3, int64_t t4);
/* Leader SCLK estimate at own SCLK t_ns. */
int64_t tf_clock_leader(const tf_clock* c, int64_t t_ns);

/* ---- thrusters: 4 corner clusters of +z, -z, counter-clockwise and clockwise thrusters ---- */
/* Corner k (0 pp, 1 mp, 2 mm, 3 pm at (+-arm, +-arm, z)): thrusters 4k + 0 (+z), 4k + 1 (-z),
 * 4k + 2 (tangential, counter-clockwise about +z), 4k + 3 (clockwise), the vehicles' t01..t16. */
typedef struct {
  double arm, z;        /* corner half-width and height of the clusters, body axes, m */
  double com[3];        /* centre of mass, body axes */
  double thrust;        /* N */
  double extra_s;       /* thrust lasts the command plus (closing - opening delay), s */
  double min_on_s;      /* shortest thrust (command >= minimum impulse bit / thrust, plus extra) */
  double period_s;      /* control period */
  double acc[8];        /* pulse modulator: owed impulse per signed pair, N s (z pairs 0-3, tangential 4-7) */
  double impulse_total; /* N s commanded so far */
} tf_rcs;

/* Ideal force per signed pair for body force F and torque tau about the centre of mass (minimum
 * norm, exact: the thruster set spans all six axes); scaled down together if a pair would exceed
 * the thrust. Returns the scale applied (1: none). */
double tf_rcs_allocate(const tf_rcs* r, const double F[3], const double tau[3], double u[8]);
/* Turns one period's pair forces into thrust durations per thruster (0: none), carrying what is
 * below the minimum impulse to the next period; on[16] in s of thrust, and the body force and
 * torque those pulses give on average over the period. */
void tf_rcs_modulate(tf_rcs* r, const double u[8], double on[16], double F_avg[3], double tau_avg[3]);
/* The force and torque (about the centre of mass) of thruster j at unit thrust. */
void tf_rcs_geometry(const tf_rcs* r, int j, double dir[3], double torque[3]);

/* ---- reaction wheels: 4 on a pyramid, spin axes (+-1, +-1, 1)/sqrt(3) (rw1..rw4) ---- */
void tf_wheel_axis(int i, double a[3]);
/* Motor torques giving the body torque tau_body (the body feels -sum tau_i a_i), plus a null-space
 * term; scaled so none exceeds max_torque. */
void tf_wheel_commands(const double tau_body[3], double null_torque, double max_torque, double out[4]);
/* Wheel momentum in body axes from tachometer speeds relative to the body. */
void tf_wheel_momentum(const double speed[4], double inertia, double h[3]);

#endif /* TF_GNC_H */
