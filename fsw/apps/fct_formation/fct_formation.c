/* FCT formation flight software (fct_formation.h): on every real-time interrupt
 *   1. ISC: the leader's clock-sync pings and manoeuvre commands, the followers' replies;
 *   2. attitude: hold the platform level at yaw 0 with the wheels (PD on a celestial + gyro
 *      complementary filter with gyro-bias estimation), wheel momentum dumped by thruster couples;
 *   3. translation: room-sensor position through an alpha-beta filter driven by the commanded
 *      impulses, PD + I with the reference's velocity and acceleration fed forward, the force made
 *      by tangential thruster pairs, pulse-width modulated by error diffusion (an impulse
 *      accumulator fires a pair once it holds a minimum impulse bit);
 *   4. the status telemetry block.
 * Followers start a manoeuvre at the SCLK time the leader commands (the leader's start converted
 * with its estimate of their clock offset: one true start on every robot). */
#include "fct_formation.h"

#include <stdio.h>
#include <string.h>

#include "fct_robot_rmem.h"
#include "fsw_app.h"
#include "fsw_hal.h"
#include "fsw_math.h" /* <math.h>, with sin, cos, atan2 and exp that give the same bits on PowerPC */

enum { MODE_INIT = 0, MODE_HOLD = 1, MODE_MANOEUVRE = 2, MODE_SAFE = 3 };
enum { MSG_PING = 1, MSG_PONG = 2, MSG_MANOEUVRE = 3, MSG_ACK = 4 };
#define NTHR 16
#define SEC 1000000000LL

/* The vehicle's thrusters t01..t16: arm and direction in platform axes (vehicles/fct_robot.yaml). */
typedef struct {
  double dx, dy;
  uint32_t mode, seq, pulse;
} thruster_def;

#define THR(n, x, y)                                                                     \
  {                                                                                      \
    x, y, FCT_ROBOT_THRUSTERS_T##n##_MODE_OFFSET, FCT_ROBOT_THRUSTERS_T##n##_SEQ_OFFSET, \
        FCT_ROBOT_THRUSTERS_T##n##_PULSE_US_OFFSET                                       \
  }
static const thruster_def kThr[NTHR] = {THR(01, 0, 1),  THR(02, 0, -1), THR(03, 0, 0), THR(04, 0, 0),
                                        THR(05, -1, 0), THR(06, 1, 0),  THR(07, 0, 0), THR(08, 0, 0),
                                        THR(09, 0, -1), THR(10, 0, 1),  THR(11, 0, 0), THR(12, 0, 0),
                                        THR(13, 1, 0),  THR(14, -1, 0), THR(15, 0, 0), THR(16, 0, 0)};
#undef THR
/* Force pairs (opposite arms, same direction: moments cancel), by body axis and sense. */
static const int kPair[2][2][2] = {{{5, 12}, {4, 13}}, /* +x: t06 t13, -x: t05 t14 */
                                   {{0, 9}, {1, 8}}};  /* +y: t01 t10, -y: t02 t09 */
/* Torque couples (no net force), by body axis and sense. */
static const int kCouple[3][2][2] = {{{6, 15}, {7, 14}}, /* +x: t07 t16, -x: t08 t15 */
                                     {{3, 10}, {2, 11}}, /* +y: t04 t11, -y: t03 t12 */
                                     {{0, 8}, {1, 9}}};  /* +z: t01 t09, -z: t02 t10 */

/* Everything that survives a cycle, in one struct registered with the critical data store
 * (fsw_cds_register): fsw_ack saves it, and a program started on a restored block continues from
 * it (fsw_cds_restore). The rest of fct_state comes from argv or is rewritten every cycle. */
typedef struct {
  int64_t now, prev_now, t_start;
  int first;
  /* clock sync: leader */
  fct_clock clk[FCT_MAX_SC];
  uint32_t ping_seq;
  int burst, ping_in_burst;
  int64_t next_ping, last_rtt;
  /* clock sync: follower (the leader's estimate of us, from its pings) */
  int li_valid;
  int64_t li_t, li_off, li_rtt;
  double li_rate;
  /* manoeuvres: start on our clock */
  int64_t start_ns[FCT_MAX_MANOEUVRES];
  unsigned char known[FCT_MAX_MANOEUVRES];
  /* leader: commands sent and acknowledged, per follower */
  int64_t acked_x[FCT_MAX_SC][FCT_MAX_MANOEUVRES], sent_at[FCT_MAX_SC][FCT_MAX_MANOEUVRES];
  unsigned char acked[FCT_MAX_SC][FCT_MAX_MANOEUVRES], sent[FCT_MAX_SC][FCT_MAX_MANOEUVRES];
  /* sensors */
  uint32_t cel_count, room_count;
  int64_t room_sclk, cel_sclk;
  double q[4], w[3], wheel_speed[3];
  int have_att, have_pos;
  /* attitude */
  double e_est[3], b_est[3];
  int desat[3];
  double desat_acc[3];
  /* translation */
  double p[2], v[2], integ[2], acc_j[2], hold[2];
  int mode, safe;
  fct_ref ref;
  /* thrusters: the command block keeps the last command of each (the simulator acts on a new seq) */
  uint32_t seq[NTHR];
  uint32_t fired, isc_rx, isc_tx;
  double impulse_total;
  uint8_t thr_img[FCT_ROBOT_THRUSTERS_SIZE];
} fct_kept;

typedef struct {
  fct_config c;
  fsw_hal h;
  double T; /* control period, s */
  fct_kept kept;
  /* scratch: rewritten every cycle */
  uint8_t wheel_img[FCT_ROBOT_WHEELS_SIZE], status_img[FCT_ROBOT_STATUS_SIZE];
  uint8_t buf[FCT_ROBOT_RMEM_MBOX_SLOT_BYTES];
} fct_state;

/* The stored form of fct_kept (int is 32 bits on every target: host and PowerPC). */
_Static_assert(sizeof(int) == 4, "int members are stored as i32");
#define F(S, m, t) FSW_CDS_FIELD(S, m, t)
static const fsw_cds_field kClockFields[] = {F(fct_clock, forget_s, FSW_CDS_F64),
                                             F(fct_clock, min_span_s, FSW_CDS_F64),
                                             F(fct_clock, horizon_s, FSW_CDS_F64),
                                             F(fct_clock, valid_sigma_ns, FSW_CDS_F64),
                                             F(fct_clock, step_ns, FSW_CDS_I64),
                                             F(fct_clock, s0, FSW_CDS_F64),
                                             F(fct_clock, sx, FSW_CDS_F64),
                                             F(fct_clock, sy, FSW_CDS_F64),
                                             F(fct_clock, sxx, FSW_CDS_F64),
                                             F(fct_clock, sxy, FSW_CDS_F64),
                                             F(fct_clock, syy, FSW_CDS_F64),
                                             F(fct_clock, points, FSW_CDS_I32),
                                             F(fct_clock, first_t_ns, FSW_CDS_I64),
                                             F(fct_clock, ref_t_ns, FSW_CDS_I64),
                                             F(fct_clock, ref_off_ns, FSW_CDS_I64),
                                             F(fct_clock, a_ns, FSW_CDS_F64),
                                             F(fct_clock, rate, FSW_CDS_F64),
                                             F(fct_clock, sigma_ns, FSW_CDS_F64),
                                             F(fct_clock, have_rate, FSW_CDS_I32),
                                             F(fct_clock, valid, FSW_CDS_I32),
                                             F(fct_clock, was_valid, FSW_CDS_I32),
                                             F(fct_clock, rtt, FSW_CDS_I64),
                                             F(fct_clock, n_rtt, FSW_CDS_I32),
                                             F(fct_clock, last_rtt_ns, FSW_CDS_I64),
                                             F(fct_clock, best_rtt_ns, FSW_CDS_I64),
                                             F(fct_clock, fit_max_rtt_ns, FSW_CDS_I64),
                                             F(fct_clock, suspect, FSW_CDS_I32),
                                             F(fct_clock, suspect_t_ns, FSW_CDS_I64),
                                             F(fct_clock, suspect_off_ns, FSW_CDS_I64),
                                             F(fct_clock, suspect_res_ns, FSW_CDS_I64),
                                             F(fct_clock, used, FSW_CDS_U32),
                                             F(fct_clock, rejected, FSW_CDS_U32),
                                             F(fct_clock, steps, FSW_CDS_U32)};
static const fsw_cds_field kRefFields[] = {F(fct_ref, pos, FSW_CDS_F64),     F(fct_ref, vel, FSW_CDS_F64),
                                           F(fct_ref, acc, FSW_CDS_F64),     F(fct_ref, theta, FSW_CDS_F64),
                                           F(fct_ref, started, FSW_CDS_I32), F(fct_ref, active, FSW_CDS_I32),
                                           F(fct_ref, last, FSW_CDS_I32)};
static const fsw_cds_field kKeptFields[] = {F(fct_kept, now, FSW_CDS_I64),
                                            F(fct_kept, prev_now, FSW_CDS_I64),
                                            F(fct_kept, t_start, FSW_CDS_I64),
                                            F(fct_kept, first, FSW_CDS_I32),
                                            FSW_CDS_STRUCT_FIELD(fct_kept, clk, fct_clock, kClockFields),
                                            F(fct_kept, ping_seq, FSW_CDS_U32),
                                            F(fct_kept, burst, FSW_CDS_I32),
                                            F(fct_kept, ping_in_burst, FSW_CDS_I32),
                                            F(fct_kept, next_ping, FSW_CDS_I64),
                                            F(fct_kept, last_rtt, FSW_CDS_I64),
                                            F(fct_kept, li_valid, FSW_CDS_I32),
                                            F(fct_kept, li_t, FSW_CDS_I64),
                                            F(fct_kept, li_off, FSW_CDS_I64),
                                            F(fct_kept, li_rtt, FSW_CDS_I64),
                                            F(fct_kept, li_rate, FSW_CDS_F64),
                                            F(fct_kept, start_ns, FSW_CDS_I64),
                                            F(fct_kept, known, FSW_CDS_U8),
                                            F(fct_kept, acked_x, FSW_CDS_I64),
                                            F(fct_kept, sent_at, FSW_CDS_I64),
                                            F(fct_kept, acked, FSW_CDS_U8),
                                            F(fct_kept, sent, FSW_CDS_U8),
                                            F(fct_kept, cel_count, FSW_CDS_U32),
                                            F(fct_kept, room_count, FSW_CDS_U32),
                                            F(fct_kept, room_sclk, FSW_CDS_I64),
                                            F(fct_kept, cel_sclk, FSW_CDS_I64),
                                            F(fct_kept, q, FSW_CDS_F64),
                                            F(fct_kept, w, FSW_CDS_F64),
                                            F(fct_kept, wheel_speed, FSW_CDS_F64),
                                            F(fct_kept, have_att, FSW_CDS_I32),
                                            F(fct_kept, have_pos, FSW_CDS_I32),
                                            F(fct_kept, e_est, FSW_CDS_F64),
                                            F(fct_kept, b_est, FSW_CDS_F64),
                                            F(fct_kept, desat, FSW_CDS_I32),
                                            F(fct_kept, desat_acc, FSW_CDS_F64),
                                            F(fct_kept, p, FSW_CDS_F64),
                                            F(fct_kept, v, FSW_CDS_F64),
                                            F(fct_kept, integ, FSW_CDS_F64),
                                            F(fct_kept, acc_j, FSW_CDS_F64),
                                            F(fct_kept, hold, FSW_CDS_F64),
                                            F(fct_kept, mode, FSW_CDS_I32),
                                            F(fct_kept, safe, FSW_CDS_I32),
                                            FSW_CDS_STRUCT_FIELD(fct_kept, ref, fct_ref, kRefFields),
                                            F(fct_kept, seq, FSW_CDS_U32),
                                            F(fct_kept, fired, FSW_CDS_U32),
                                            F(fct_kept, isc_rx, FSW_CDS_U32),
                                            F(fct_kept, isc_tx, FSW_CDS_U32),
                                            F(fct_kept, impulse_total, FSW_CDS_F64),
                                            F(fct_kept, thr_img, FSW_CDS_U8)};
#undef F

static double clampd(double x, double lo, double hi) {
  return x < lo ? lo : x > hi ? hi : x;
}

static int send(fct_state* s, int to, const uint8_t* msg, uint32_t size) {
  if (fsw_isc_send(&s->h, (uint32_t)to, msg, size) != FSW_OK) return 0;
  ++s->kept.isc_tx;
  return 1;
}

/* ---- ISC ---- */
static void on_message(fct_state* s, uint32_t from, int64_t tag, int64_t rx, const uint8_t* m,
                       uint32_t size) {
  const fct_config* c = &s->c;
  uint32_t type;
  if (size < 4 || from >= (uint32_t)c->count || (int)from == c->id) return;
  type = fsw_be_get_u32(m, 0);
  if (type == MSG_PING && size >= 40 && (int)from == c->leader) {
    uint8_t r[24];
    s->kept.li_valid = (int)fsw_be_get_u32(m, 8);
    s->kept.li_t = tag;
    s->kept.li_off = fsw_be_get_i64(m, 16);
    s->kept.li_rate = fsw_be_get_f64(m, 24);
    s->kept.li_rtt = fsw_be_get_i64(m, 32);
    fsw_be_put_u32(r, 0, MSG_PONG);
    fsw_be_put_u32(r, 4, fsw_be_get_u32(m, 4));
    fsw_be_put_i64(r, 8, tag);       /* t1: the ping's time tag */
    fsw_be_put_i64(r, 16, rx);       /* t2: its arrival on our clock */
    send(s, c->leader, r, sizeof r); /* t3: this reply's own time tag */
  } else if (type == MSG_PONG && size >= 24 && c->id == c->leader) {
    fct_clock_add(&s->kept.clk[from], fsw_be_get_i64(m, 8), fsw_be_get_i64(m, 16), tag, rx);
    s->kept.last_rtt = s->kept.clk[from].last_rtt_ns;
  } else if (type == MSG_MANOEUVRE && size >= 16 && (int)from == c->leader) {
    const uint32_t k = fsw_be_get_u32(m, 4);
    uint8_t r[16];
    if (k >= (uint32_t)c->n_manoeuvres) return;
    /* the latest time wins until the manoeuvre has started here */
    if (!s->kept.known[k] || s->kept.now < s->kept.start_ns[k]) {
      s->kept.start_ns[k] = fsw_be_get_i64(m, 8);
      s->kept.known[k] = 1;
    }
    fsw_be_put_u32(r, 0, MSG_ACK);
    fsw_be_put_u32(r, 4, k);
    fsw_be_put_i64(r, 8, s->kept.start_ns[k]);
    send(s, c->leader, r, sizeof r);
  } else if (type == MSG_ACK && size >= 16 && c->id == c->leader) {
    const uint32_t k = fsw_be_get_u32(m, 4);
    if (k >= (uint32_t)c->n_manoeuvres) return;
    s->kept.acked[from][k] = 1;
    s->kept.acked_x[from][k] = fsw_be_get_i64(m, 8);
  }
}

static void receive_all(fct_state* s) {
  int i;
  for (i = 0; i < 64; ++i) {
    uint32_t from = 0, size = 0;
    int64_t tag = 0, rx = 0;
    const int r = fsw_isc_receive_at(&s->h, &from, &tag, &rx, s->buf, sizeof s->buf, &size);
    if (r == FSW_EMPTY) break;
    if (r != FSW_OK) break; /* too big for a slot: cannot be ours */
    ++s->kept.isc_rx;
    on_message(s, from, tag, rx, s->buf, size);
  }
}

/* Leader: sync bursts at the start, a quarter and a half period (the rate early), then every
 * period; each burst is sync_pings round trips sync_spacing_s apart to every follower. */
static int64_t burst_start(const fct_state* s, int b) {
  const double P = s->c.sync_period_s;
  const double at = b == 0 ? 0 : b == 1 ? P / 4 : b == 2 ? P / 2 : P * (b - 2);
  return s->kept.t_start + (int64_t)llround(at * 1e9);
}

static void leader_isc(fct_state* s) {
  const fct_config* c = &s->c;
  int f, k;
  if (s->kept.now >= s->kept.next_ping) {
    for (f = 0; f < c->count; ++f) {
      uint8_t m[40];
      const fct_clock* e = &s->kept.clk[f];
      if (f == c->id) continue;
      fsw_be_put_u32(m, 0, MSG_PING);
      fsw_be_put_u32(m, 4, s->kept.ping_seq);
      fsw_be_put_u32(m, 8, (uint32_t)e->valid);
      fsw_be_put_u32(m, 12, 0);
      fsw_be_put_i64(m, 16, fct_clock_offset(e, s->kept.now));
      fsw_be_put_f64(m, 24, e->rate);
      fsw_be_put_i64(m, 32, e->last_rtt_ns);
      send(s, f, m, sizeof m);
    }
    ++s->kept.ping_seq;
    if (++s->kept.ping_in_burst < c->sync_pings) {
      s->kept.next_ping += (int64_t)llround(c->sync_spacing_s * 1e9);
    } else {
      s->kept.ping_in_burst = 0;
      s->kept.next_ping = burst_start(s, ++s->kept.burst);
    }
  }
  /* manoeuvre commands: from manoeuvre_lead_s before the start, every second until acknowledged
   * (again if the estimate moves by more than 100 us while over a second remains) */
  for (k = 0; k < c->n_manoeuvres; ++k) {
    const int64_t at = c->man[k].at_ns, end = at + c->man[k].duration_ns;
    if (s->kept.now < at - (int64_t)llround(c->manoeuvre_lead_s * 1e9) || s->kept.now >= end) continue;
    for (f = 0; f < c->count; ++f) {
      int64_t x, d;
      int need;
      if (f == c->id) continue;
      /* a valid estimate, or in the last 3 s whatever estimate there is (better than none) */
      if (!s->kept.clk[f].valid && !(s->kept.clk[f].points > 0 && s->kept.now >= at - 3 * SEC)) continue;
      x = at + fct_clock_offset(&s->kept.clk[f], at);
      d = x - s->kept.acked_x[f][k];
      need = !s->kept.acked[f][k] || (s->kept.now < at - SEC && (d > 100000 || d < -100000));
      if (need && (!s->kept.sent[f][k] || s->kept.now - s->kept.sent_at[f][k] >= SEC)) {
        uint8_t m[16];
        fsw_be_put_u32(m, 0, MSG_MANOEUVRE);
        fsw_be_put_u32(m, 4, (uint32_t)k);
        fsw_be_put_i64(m, 8, x);
        if (send(s, f, m, sizeof m)) {
          s->kept.sent[f][k] = 1;
          s->kept.sent_at[f][k] = s->kept.now;
        }
      }
    }
  }
}

/* ---- Sensors ---- */
static void read_sensors(fct_state* s) {
  uint8_t b[FCT_ROBOT_RMEM_MAX_BLOCK_SIZE];
  uint32_t n;
  fsw_read_block(&s->h, FCT_ROBOT_GYRO_OFFSET, FCT_ROBOT_GYRO_SIZE, b);
  if (fct_robot_gyro_count(b) > 0) {
    s->kept.w[0] = fct_robot_gyro_rate_x(b);
    s->kept.w[1] = fct_robot_gyro_rate_y(b);
    s->kept.w[2] = fct_robot_gyro_rate_z(b);
  }
  fsw_read_block(&s->h, FCT_ROBOT_WHEEL_TACH_OFFSET, FCT_ROBOT_WHEEL_TACH_SIZE, b);
  s->kept.wheel_speed[0] = fct_robot_wheel_tach_speed_x(b);
  s->kept.wheel_speed[1] = fct_robot_wheel_tach_speed_y(b);
  s->kept.wheel_speed[2] = fct_robot_wheel_tach_speed_z(b);
  fsw_read_block(&s->h, FCT_ROBOT_CELESTIAL_OFFSET, FCT_ROBOT_CELESTIAL_SIZE, b);
  n = fct_robot_celestial_count(b);
  if (n != s->kept.cel_count) {
    double q[4], nq;
    s->kept.cel_count = n;
    q[0] = fct_robot_celestial_q_w(b);
    q[1] = fct_robot_celestial_q_x(b);
    q[2] = fct_robot_celestial_q_y(b);
    q[3] = fct_robot_celestial_q_z(b);
    nq = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (nq > 0.5 && nq < 1.5) {
      double e[3], sg;
      int i;
      for (i = 0; i < 4; ++i) s->kept.q[i] = q[i] / nq;
      /* attitude error against the reference (level, yaw 0): small-angle vector, body axes */
      sg = s->kept.q[0] < 0 ? -2.0 : 2.0;
      for (i = 0; i < 3; ++i) e[i] = sg * s->kept.q[i + 1];
      if (!s->kept.have_att) {
        for (i = 0; i < 3; ++i) s->kept.e_est[i] = e[i];
        s->kept.have_att = 1;
      } else {
        /* complementary filter: the gyro-propagated error pulled towards the celestial one, the
         * gyro bias estimated from what the pull needs */
        const double Tc = clampd((double)(fct_robot_celestial_sclk_ns(b) - s->kept.cel_sclk) * 1e-9, 0.01, 1);
        for (i = 0; i < 3; ++i) {
          const double r = e[i] - s->kept.e_est[i];
          s->kept.e_est[i] += s->c.att_filter_gain * r;
          s->kept.b_est[i] -= s->c.att_bias_gain * r / Tc;
        }
      }
      s->kept.cel_sclk = fct_robot_celestial_sclk_ns(b);
    }
  }
  fsw_read_block(&s->h, FCT_ROBOT_ROOM_OFFSET, FCT_ROBOT_ROOM_SIZE, b);
  n = fct_robot_room_count(b);
  if (n != s->kept.room_count && s->kept.have_att) {
    /* bearing centre = beacon - R_WS (position + [0, 0, sensor_arm]) */
    const double* q = s->kept.q;
    const double r[3] = {fct_robot_room_position_x(b), fct_robot_room_position_y(b),
                         fct_robot_room_position_z(b) + s->c.sensor_arm_m};
    const double R00 = 1 - 2 * (q[2] * q[2] + q[3] * q[3]), R01 = 2 * (q[1] * q[2] - q[0] * q[3]),
                 R02 = 2 * (q[1] * q[3] + q[0] * q[2]);
    const double R10 = 2 * (q[1] * q[2] + q[0] * q[3]), R11 = 1 - 2 * (q[1] * q[1] + q[3] * q[3]),
                 R12 = 2 * (q[2] * q[3] - q[0] * q[1]);
    const double z[2] = {s->c.beacon_m[0] - (R00 * r[0] + R01 * r[1] + R02 * r[2]),
                         s->c.beacon_m[1] - (R10 * r[0] + R11 * r[1] + R12 * r[2])};
    const int64_t sclk = fct_robot_room_sclk_ns(b);
    int i;
    if (!s->kept.have_pos) {
      for (i = 0; i < 2; ++i) {
        s->kept.p[i] = z[i];
        s->kept.v[i] = 0;
      }
      s->kept.have_pos = 1;
    } else {
      const double age = clampd((double)(s->kept.now - sclk) * 1e-9, 0, 1);
      const double Tm = clampd((double)(sclk - s->kept.room_sclk) * 1e-9, 0.01, 1);
      for (i = 0; i < 2; ++i) {
        const double res = z[i] - (s->kept.p[i] - s->kept.v[i] * age);
        s->kept.p[i] += s->c.est_alpha * res;
        s->kept.v[i] += s->c.est_beta / Tm * res;
      }
    }
    s->kept.room_count = n;
    s->kept.room_sclk = sclk;
  }
}

/* ---- Attitude ---- */
static void attitude(fct_state* s) {
  const fct_config* c = &s->c;
  const double wa = c->att_bandwidth, kp = c->inertia_kg_m2 * wa * wa,
               kd = 2 * c->att_damping * wa * c->inertia_kg_m2;
  int i;
  for (i = 0; i < 3; ++i) {
    double tau = 0;
    const double sp = s->kept.wheel_speed[i];
    /* momentum dump (hysteresis): thruster couples push the body against the wheel's momentum at
     * desat_torque_n_m on average (translation() fires them); the wheel takes that torque as a
     * feed-forward, so the platform keeps its attitude while the wheel slows */
    if (!s->kept.desat[i] && fabs(sp) > c->desat_start_rad_s) s->kept.desat[i] = 1;
    if (s->kept.desat[i] && fabs(sp) < c->desat_stop_rad_s) s->kept.desat[i] = 0;
    if (s->kept.have_att) tau = -kp * s->kept.e_est[i] - kd * (s->kept.w[i] - s->kept.b_est[i]);
    if (s->kept.desat[i]) tau -= (sp > 0 ? -1 : 1) * c->desat_torque_n_m;
    /* the body feels minus the motor torque */
    fsw_be_put_f64(s->wheel_img,
                   i == 0   ? FCT_ROBOT_WHEELS_RW_X_TORQUE_OFFSET
                   : i == 1 ? FCT_ROBOT_WHEELS_RW_Y_TORQUE_OFFSET
                            : FCT_ROBOT_WHEELS_RW_Z_TORQUE_OFFSET,
                   clampd(-tau, -c->wheel_max_torque_n_m, c->wheel_max_torque_n_m));
  }
  fsw_write_block(&s->h, FCT_ROBOT_WHEELS_OFFSET, FCT_ROBOT_WHEELS_SIZE, s->wheel_img);
}

/* ---- Translation and thrusters ---- */
static void translation(fct_state* s) {
  const fct_config* c = &s->c;
  const double F = c->thrust_n, ext = c->valve_close_s - c->valve_open_s;
  const double w_min = (ceil(c->min_impulse_n_s / F * 1e6) + 2) * 1e-6;
  const double w_max = s->T - c->valve_close_s - 0.001;
  const double j_min = F * (w_min + ext), j_max = F * (w_max + ext);
  double j[NTHR];
  double cy = 1, sy = 0, jb[2], fb[2] = {0, 0}, jr[2];
  int i, a, any = 0;
  memset(j, 0, sizeof j);
  if (s->kept.have_att) {
    /* platform yaw from the celestial attitude: x axis in the room */
    const double* q = s->kept.q;
    const double r00 = 1 - 2 * (q[2] * q[2] + q[3] * q[3]), r10 = 2 * (q[1] * q[2] + q[0] * q[3]);
    const double nr = sqrt(r00 * r00 + r10 * r10);
    if (nr > 1e-6) {
      cy = r00 / nr;
      sy = r10 / nr;
    }
  }
  if (s->kept.have_pos && w_max > w_min) {
    const double wn = c->pos_bandwidth, kp = wn * wn, kd = 2 * c->pos_damping * wn;
    const double ki = kp * wn * c->pos_ki_ratio;
    double e[2], ev[2], acc[2], an;
    for (a = 0; a < 2; ++a) {
      const double r = s->kept.safe ? s->kept.hold[a] : s->kept.ref.pos[a];
      const double rv = s->kept.safe ? 0 : s->kept.ref.vel[a];
      e[a] = r - s->kept.p[a];
      ev[a] = rv - s->kept.v[a];
    }
    if (c->deadband_m > 0) {
      const double en = sqrt(e[0] * e[0] + e[1] * e[1]);
      const double k = en > c->deadband_m ? (en - c->deadband_m) / en : 0;
      e[0] *= k;
      e[1] *= k;
    }
    {
      /* PD as a velocity loop: the position error asks for a speed kp/kd e, limited to max_speed
       * (acquisition and recovery at a bounded speed, so at a bounded propellant cost) */
      const double en = sqrt(e[0] * e[0] + e[1] * e[1]);
      const double vlim = en * kp / kd > c->max_speed ? c->max_speed / (en * kp / kd) : 1.0;
      for (a = 0; a < 2; ++a) {
        /* integral only near the reference (no wind-up during acquisition) */
        if (ki > 0 && en < c->integral_zone_m) {
          const double lim = 0.05 * c->max_accel / ki;
          s->kept.integ[a] = clampd(s->kept.integ[a] + e[a] * s->T, -lim, lim);
        }
        acc[a] = (s->kept.safe ? 0 : s->kept.ref.acc[a]) + kd * (ev[a] + vlim * kp / kd * e[a]) +
                 ki * s->kept.integ[a];
      }
    }
    an = sqrt(acc[0] * acc[0] + acc[1] * acc[1]);
    if (an > c->max_accel) {
      acc[0] *= c->max_accel / an;
      acc[1] *= c->max_accel / an;
    }
    for (a = 0; a < 2; ++a)
      s->kept.acc_j[a] = clampd(s->kept.acc_j[a] + c->mass_kg * acc[a] * s->T, -4 * j_max, 4 * j_max);
    /* the accumulated impulse in platform axes, fired by pairs once it holds a pair's minimum */
    jb[0] = cy * s->kept.acc_j[0] + sy * s->kept.acc_j[1];
    jb[1] = -sy * s->kept.acc_j[0] + cy * s->kept.acc_j[1];
    for (a = 0; a < 2; ++a) {
      const double m = fabs(jb[a]);
      if (m >= 2 * j_min) {
        const int* pr = kPair[a][jb[a] > 0 ? 0 : 1];
        const double each = m / 2 > j_max ? j_max : m / 2;
        j[pr[0]] += each;
        j[pr[1]] += each;
      }
    }
  }
  /* wheel momentum dump: a couple against each wheel past the threshold */
  for (a = 0; a < 3; ++a) {
    const double sp = s->kept.wheel_speed[a];
    if (!s->kept.desat[a] || w_max <= w_min) {
      s->kept.desat_acc[a] = 0;
      continue;
    }
    s->kept.desat_acc[a] += (sp > 0 ? -1 : 1) * c->desat_torque_n_m * s->T;
    if (fabs(s->kept.desat_acc[a]) >= 2 * c->arm_m * j_min) {
      const int* cp = kCouple[a][s->kept.desat_acc[a] > 0 ? 0 : 1];
      j[cp[0]] += j_min;
      j[cp[1]] += j_min;
      s->kept.desat_acc[a] -= (s->kept.desat_acc[a] > 0 ? 1 : -1) * 2 * c->arm_m * j_min;
    }
  }
  /* pulses: thrust lasts the width plus the closing-minus-opening delay */
  for (i = 0; i < NTHR; ++i) {
    double w, got;
    uint32_t us;
    if (j[i] <= 0) continue;
    w = clampd(j[i] / F - ext, w_min, w_max);
    us = (uint32_t)lround(w * 1e6);
    got = F * ((double)us * 1e-6 + ext);
    fb[0] += kThr[i].dx * got;
    fb[1] += kThr[i].dy * got;
    s->kept.impulse_total += got;
    fsw_be_put_u32(s->kept.thr_img, kThr[i].mode, 2);
    fsw_be_put_u32(s->kept.thr_img, kThr[i].seq, ++s->kept.seq[i]);
    fsw_be_put_u32(s->kept.thr_img, kThr[i].pulse, us);
    ++s->kept.fired;
    any = 1;
  }
  if (any || s->kept.first)
    fsw_write_block(&s->h, FCT_ROBOT_THRUSTERS_OFFSET, FCT_ROBOT_THRUSTERS_SIZE, s->kept.thr_img);
  /* what was fired leaves the accumulator and moves the velocity estimate */
  jr[0] = cy * fb[0] - sy * fb[1];
  jr[1] = sy * fb[0] + cy * fb[1];
  for (a = 0; a < 2; ++a) {
    s->kept.acc_j[a] -= jr[a];
    s->kept.v[a] += jr[a] / c->mass_kg;
  }
}

static void write_status(fct_state* s) {
  const fct_config* c = &s->c;
  uint8_t* b = s->status_img;
  uint32_t valid = 0;
  int64_t off[4] = {0, 0, 0, 0};
  int k;
  if (c->id == c->leader) {
    for (k = 0; k < c->count && k < 4; ++k) {
      if (k == c->id || !s->kept.clk[k].valid) continue;
      off[k] = fct_clock_offset(&s->kept.clk[k], s->kept.now);
      valid |= 1u << k;
    }
  } else if (s->kept.li_valid && c->leader < 4) {
    /* the leader's estimate of us (ours minus its), carried to now: theirs minus ours */
    const int64_t tl = s->kept.now - s->kept.li_off;
    off[c->leader] = -(s->kept.li_off + (int64_t)(s->kept.li_rate * (double)(tl - s->kept.li_t)));
    valid |= 1u << c->leader;
  }
  fct_robot_status_set_mode(b, (uint32_t)s->kept.mode);
  fct_robot_status_set_step(b, (uint32_t)(s->kept.ref.last + 1));
  fct_robot_status_set_pos_x(b, s->kept.p[0]);
  fct_robot_status_set_pos_y(b, s->kept.p[1]);
  fct_robot_status_set_vel_x(b, s->kept.v[0]);
  fct_robot_status_set_vel_y(b, s->kept.v[1]);
  fct_robot_status_set_ref_x(b, s->kept.safe ? s->kept.hold[0] : s->kept.ref.pos[0]);
  fct_robot_status_set_ref_y(b, s->kept.safe ? s->kept.hold[1] : s->kept.ref.pos[1]);
  fct_robot_status_set_yaw_ref(b, 0);
  fct_robot_status_set_clock_offset_0(b, off[0]);
  fct_robot_status_set_clock_offset_1(b, off[1]);
  fct_robot_status_set_clock_offset_2(b, off[2]);
  fct_robot_status_set_clock_offset_3(b, off[3]);
  fct_robot_status_set_clock_valid(b, valid);
  fct_robot_status_set_manoeuvres(b, (uint32_t)s->kept.ref.started);
  fct_robot_status_set_manoeuvre_sclk_ns(b, s->kept.ref.last >= 0 ? s->kept.start_ns[s->kept.ref.last] : 0);
  fct_robot_status_set_sync_rtt_ns(b, c->id == c->leader ? s->kept.last_rtt : s->kept.li_rtt);
  fct_robot_status_set_isc_received(b, s->kept.isc_rx);
  fct_robot_status_set_isc_sent(b, s->kept.isc_tx);
  fsw_write_block(&s->h, FCT_ROBOT_STATUS_OFFSET, FCT_ROBOT_STATUS_SIZE, b);
}

static void step(fct_state* s) {
  const fct_config* c = &s->c;
  int i;
  s->kept.now = fsw_sclk_ns(&s->h);
  if (s->kept.first) {
    s->kept.t_start = s->kept.now;
    s->kept.next_ping = s->kept.now;
  } else {
    /* predict the position to this interrupt */
    const double dt = clampd((double)(s->kept.now - s->kept.prev_now) * 1e-9, 0, 1);
    for (i = 0; i < 2; ++i) s->kept.p[i] += s->kept.v[i] * dt;
    /* and the attitude error by the gyro (bias removed) */
    for (i = 0; i < 3; ++i) s->kept.e_est[i] += (s->kept.w[i] - s->kept.b_est[i]) * dt;
  }
  receive_all(s);
  read_sensors(s);
  fct_reference(c, c->id, s->kept.start_ns, s->kept.known, s->kept.now, &s->kept.ref);
  if (s->kept.have_pos && !s->kept.safe &&
      s->kept.p[0] * s->kept.p[0] + s->kept.p[1] * s->kept.p[1] > c->safe_radius_m * c->safe_radius_m) {
    s->kept.safe = 1; /* near the wall: stop and hold here for the rest of the run */
    s->kept.hold[0] = s->kept.p[0];
    s->kept.hold[1] = s->kept.p[1];
    for (i = 0; i < 2; ++i) s->kept.integ[i] = 0;
  }
  s->kept.mode = s->kept.safe         ? MODE_SAFE
                 : !s->kept.have_pos  ? MODE_INIT
                 : s->kept.ref.active ? MODE_MANOEUVRE
                                      : MODE_HOLD;
  attitude(s);
  translation(s);
  if (c->id == c->leader) leader_isc(s);
  write_status(s);
  s->kept.prev_now = s->kept.now;
  s->kept.first = 0;
}

static int usage(const char* why) {
  fprintf(stderr,
          "fct_formation: %s\nusage: fct_formation --block NAME --interface fct_robot --id K --count N "
          "--rti-hz R --leader L --centre x,y,z --slot ID:x,y,z... [--manoeuvre "
          "rotate:AT_S:DURATION_S:ANGLE_DEG] [--manoeuvre reconfigure:AT_S:DURATION_S:x0,y0,z0,...] "
          "[--sync-period-s S] [tuning options]\n",
          why);
  return 2;
}

int fct_formation_main(int argc, char** argv) {
  fct_state st;
  fct_state* s = &st;
  char err[256];
  int k;
  memset(s, 0, sizeof *s);
  if (fct_parse_args(argc, argv, &s->c, err, sizeof err) != 0) return usage(err);
  s->T = 1.0 / s->c.rti_hz;
  s->kept.first = 1;
  for (k = 0; k < FCT_MAX_SC; ++k)
    fct_clock_init(&s->kept.clk[k], s->c.clock_window_s, s->c.sync_period_s / 5, 1500000, s->c.sync_period_s,
                   s->c.clock_sigma_us * 1e3);
  if (s->c.id == s->c.leader) {
    /* the plan runs on the leader's own clock */
    for (k = 0; k < s->c.n_manoeuvres; ++k) {
      s->kept.start_ns[k] = s->c.man[k].at_ns;
      s->kept.known[k] = 1;
    }
  }
  fct_reference(&s->c, s->c.id, s->kept.start_ns, s->kept.known, 0, &s->kept.ref);
  if (fsw_open(&s->h, s->c.block, FCT_ROBOT_RMEM_LAYOUT_HASH, FCT_ROBOT_RMEM_SIZE, err, sizeof err) !=
      FSW_OK) {
    fprintf(stderr, "fct_formation: %s\n", err);
    return 1;
  }
  /* the state as on a cold start, or as it was after the cycle a restored block was saved at */
  if (fsw_cds_register(&s->h, &s->kept, sizeof s->kept, kKeptFields,
                       sizeof kKeptFields / sizeof kKeptFields[0], err, sizeof err) != FSW_OK ||
      fsw_cds_restore(&s->h, err, sizeof err) == FSW_ERROR) {
    fprintf(stderr, "fct_formation: %s\n", err);
    fsw_close(&s->h);
    return 1;
  }
  for (;;) {
    uint32_t irq = 0;
    const int r = fsw_wait_interrupt(&s->h, (int64_t)s->c.timeout_ms * 1000000, &irq);
    if (r == FSW_STOP) break;
    if (r != FSW_OK) continue;
    step(s);
    fsw_ack(&s->h);
  }
  fsw_close(&s->h);
  return 0;
}

FSW_APP_MAIN(fct_formation_main)
