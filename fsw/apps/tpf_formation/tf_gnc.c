/* Guidance, navigation and control of tpf_formation: see tf_gnc.h. */
#include "tf_gnc.h"

#include <string.h>

#include "fsw_math.h" /* <math.h>, with sin, cos, atan2 and exp that give the same bits on PowerPC */

/* ---- vectors, matrices, quaternions ---- */

void tf_v_set(double v[3], double x, double y, double z) {
  v[0] = x;
  v[1] = y;
  v[2] = z;
}
void tf_v_copy(double out[3], const double v[3]) {
  out[0] = v[0];
  out[1] = v[1];
  out[2] = v[2];
}
void tf_v_add(double out[3], const double a[3], const double b[3]) {
  int i;
  for (i = 0; i < 3; ++i) out[i] = a[i] + b[i];
}
void tf_v_sub(double out[3], const double a[3], const double b[3]) {
  int i;
  for (i = 0; i < 3; ++i) out[i] = a[i] - b[i];
}
void tf_v_scale(double out[3], const double a[3], double s) {
  int i;
  for (i = 0; i < 3; ++i) out[i] = a[i] * s;
}
double tf_v_dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
void tf_v_cross(double out[3], const double a[3], const double b[3]) {
  const double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
  out[0] = x;
  out[1] = y;
  out[2] = z;
}
double tf_v_norm(const double a[3]) {
  return sqrt(tf_v_dot(a, a));
}
void tf_m_vec(double out[3], double m[3][3], const double v[3]) {
  double r[3];
  int i;
  for (i = 0; i < 3; ++i) r[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
  tf_v_copy(out, r);
}
void tf_mt_vec(double out[3], double m[3][3], const double v[3]) {
  double r[3];
  int i;
  for (i = 0; i < 3; ++i) r[i] = m[0][i] * v[0] + m[1][i] * v[1] + m[2][i] * v[2];
  tf_v_copy(out, r);
}
int tf_m_inv(double out[3][3], double m[3][3]) {
  const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
  double inv;
  if (!(fabs(det) > 1e-300)) return 0;
  inv = 1.0 / det;
  out[0][0] = c00 * inv;
  out[1][0] = c01 * inv;
  out[2][0] = c02 * inv;
  out[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv;
  out[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv;
  out[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv;
  out[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv;
  out[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv;
  out[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv;
  return 1;
}
void tf_q_mul(double out[4], const double a[4], const double b[4]) {
  double r[4];
  r[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  r[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  r[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  r[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
  memcpy(out, r, sizeof r);
}
void tf_q_conj(double out[4], const double q[4]) {
  out[0] = q[0];
  out[1] = -q[1];
  out[2] = -q[2];
  out[3] = -q[3];
}
void tf_q_normalize(double q[4]) {
  const double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  int i;
  if (!(n > 0)) {
    q[0] = 1;
    q[1] = q[2] = q[3] = 0;
    return;
  }
  for (i = 0; i < 4; ++i) q[i] /= n;
}
void tf_q_to_m(double m[3][3], const double q[4]) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  m[0][0] = 1 - 2 * (y * y + z * z);
  m[0][1] = 2 * (x * y - w * z);
  m[0][2] = 2 * (x * z + w * y);
  m[1][0] = 2 * (x * y + w * z);
  m[1][1] = 1 - 2 * (x * x + z * z);
  m[1][2] = 2 * (y * z - w * x);
  m[2][0] = 2 * (x * z - w * y);
  m[2][1] = 2 * (y * z + w * x);
  m[2][2] = 1 - 2 * (x * x + y * y);
}
void tf_q_from_rotvec(double q[4], const double r[3]) {
  const double angle = tf_v_norm(r);
  double s;
  if (angle < 1e-12) {
    q[0] = 1;
    q[1] = 0.5 * r[0];
    q[2] = 0.5 * r[1];
    q[3] = 0.5 * r[2];
    tf_q_normalize(q);
    return;
  }
  s = sin(0.5 * angle) / angle;
  q[0] = cos(0.5 * angle);
  q[1] = r[0] * s;
  q[2] = r[1] * s;
  q[3] = r[2] * s;
}
void tf_q_to_rotvec(double r[3], const double q_in[4]) {
  double q[4], vn, angle, s;
  memcpy(q, q_in, sizeof q);
  if (q[0] < 0) {
    q[0] = -q[0];
    q[1] = -q[1];
    q[2] = -q[2];
    q[3] = -q[3];
  }
  vn = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (vn < 1e-12) {
    r[0] = 2 * q[1];
    r[1] = 2 * q[2];
    r[2] = 2 * q[3];
    return;
  }
  angle = 2 * atan2(vn, q[0]);
  s = angle / vn;
  r[0] = q[1] * s;
  r[1] = q[2] * s;
  r[2] = q[3] * s;
}
void tf_q_rot(double out[3], const double q[4], const double v[3]) {
  double m[3][3];
  tf_q_to_m(m, q);
  tf_m_vec(out, m, v);
}
void tf_q_irot(double out[3], const double q[4], const double v[3]) {
  double m[3][3];
  tf_q_to_m(m, q);
  tf_mt_vec(out, m, v);
}
void tf_q_yaw(double q[4], double yaw) {
  q[0] = cos(0.5 * yaw);
  q[1] = 0;
  q[2] = 0;
  q[3] = sin(0.5 * yaw);
}
void tf_q_roll(double q[4], double roll) {
  q[0] = cos(0.5 * roll);
  q[1] = sin(0.5 * roll);
  q[2] = 0;
  q[3] = 0;
}
double tf_wrap(double a) {
  while (a > TF_PI) a -= 2 * TF_PI;
  while (a <= -TF_PI) a += 2 * TF_PI;
  return a;
}

/* ---- the formation plan ---- */

static double profile(double tau) {
  if (tau <= 0) return 0;
  if (tau >= 1) return 1;
  return 0.5 * (1 - cos(TF_PI * tau));
}

void tf_plan_eval(const tf_plan* p, double t, double* theta, double slots[TF_MAX_SC][3], int* started) {
  int m, k;
  *theta = 0;
  *started = 0;
  memcpy(slots, p->slots, sizeof(double) * 3 * TF_MAX_SC);
  for (m = 0; m < p->nman; ++m) {
    const tf_manoeuvre* x = &p->man[m];
    const double s = profile((t - x->at_s) / x->duration_s);
    if (t >= x->at_s) ++*started;
    if (x->kind == 0) {
      *theta += x->angle_rad * s;
    } else {
      for (k = 0; k < p->count; ++k) {
        int j;
        for (j = 0; j < 3; ++j) slots[k][j] += (x->slots[k][j] - slots[k][j]) * s;
      }
    }
  }
}

void tf_plan_relative(const tf_plan* p, int id, double t, double out[3], double* theta) {
  double slots[TF_MAX_SC][3], d[3], c, s;
  int started;
  tf_plan_eval(p, t, theta, slots, &started);
  tf_v_sub(d, slots[id], slots[p->leader]);
  c = cos(*theta);
  s = sin(*theta);
  out[0] = c * d[0] - s * d[1];
  out[1] = s * d[0] + c * d[1];
  out[2] = d[2];
}

/* ---- attitude filter ---- */

void tf_att_init(tf_attitude* a, double gain, double roll_a, double roll_b, double cross_sigma,
                 double about_sigma) {
  memset(a, 0, sizeof *a);
  a->q[0] = 1;
  a->gain = gain;
  tf_q_roll(a->mount[0], roll_a);
  tf_q_roll(a->mount[1], roll_b);
  a->cross_sigma = cross_sigma;
  a->about_sigma = about_sigma;
}

void tf_att_propagate(tf_attitude* a, const double w[3], double dt) {
  double r[3], dq[4];
  tf_v_copy(a->w, w);
  if (!a->initialised) return;
  tf_v_scale(r, w, dt);
  tf_q_from_rotvec(dq, r);
  tf_q_mul(a->q, a->q, dq);
  tf_q_normalize(a->q);
}

/* Information of tracker k's error in body axes: R_BS diag(1/c^2, 1/c^2, 1/a^2) R_BS^T. */
static void tracker_info(const tf_attitude* a, int k, double W[3][3]) {
  double R[3][3], d[3];
  int i, j;
  tf_q_to_m(R, a->mount[k]);
  d[0] = d[1] = 1.0 / (a->cross_sigma * a->cross_sigma);
  d[2] = 1.0 / (a->about_sigma * a->about_sigma);
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j)
      W[i][j] = R[i][0] * d[0] * R[j][0] + R[i][1] * d[1] * R[j][1] + R[i][2] * d[2] * R[j][2];
}

void tf_att_update(tf_attitude* a, const int have[2], double q_ws[2][4]) {
  double W[3][3] = {{0}}, b[3] = {0}, Winv[3][3], delta[3], dq[4], qb[2][4];
  int k, i, j, n = 0;
  for (k = 0; k < 2; ++k) {
    double mc[4];
    if (!have[k]) continue;
    tf_q_conj(mc, a->mount[k]);
    tf_q_mul(qb[k], q_ws[k], mc); /* R_WB = R_WS R_BS^T */
    tf_q_normalize(qb[k]);
    ++n;
  }
  if (n == 0) return;
  if (!a->initialised) {
    for (k = 0; k < 2; ++k)
      if (have[k]) {
        memcpy(a->q, qb[k], sizeof a->q);
        break;
      }
    a->initialised = 1;
    a->updates = 1;
    return;
  }
  for (k = 0; k < 2; ++k) {
    double qc[4], e[4], d[3], Wk[3][3], wd[3];
    if (!have[k]) continue;
    tf_q_conj(qc, a->q);
    tf_q_mul(e, qc, qb[k]);
    tf_q_to_rotvec(d, e);
    tracker_info(a, k, Wk);
    tf_m_vec(wd, Wk, d);
    for (i = 0; i < 3; ++i) {
      b[i] += wd[i];
      for (j = 0; j < 3; ++j) W[i][j] += Wk[i][j];
    }
  }
  if (!tf_m_inv(Winv, W)) return;
  tf_m_vec(delta, Winv, b);
  ++a->updates;
  {
    /* Fast start (1/n for the first samples), then the filter's own gain. */
    const double g = a->gain > 1.0 / (double)a->updates ? a->gain : 1.0 / (double)a->updates;
    tf_v_scale(delta, delta, g);
  }
  tf_q_from_rotvec(dq, delta);
  tf_q_mul(a->q, a->q, dq);
  tf_q_normalize(a->q);
}

/* ---- relative navigation Kalman filter ---- */

void tf_kf_reset(tf_kf* k, const double r[3], double Rm[3][3], double sigma_v) {
  int i, j;
  memset(k->x, 0, sizeof k->x);
  memset(k->P, 0, sizeof k->P);
  for (i = 0; i < 3; ++i) {
    k->x[i] = r[i];
    for (j = 0; j < 3; ++j) k->P[i][j] = Rm[i][j];
    k->P[3 + i][3 + i] = sigma_v * sigma_v;
  }
  k->initialised = 1;
}

void tf_kf_predict(tf_kf* k, const double accel[3], double dt) {
  double FP[6][6], P[6][6];
  int i, j, m;
  const double q = k->q_psd;
  for (i = 0; i < 3; ++i) {
    k->x[i] += k->x[3 + i] * dt + 0.5 * accel[i] * dt * dt;
    k->x[3 + i] += accel[i] * dt;
  }
  /* F = [[I, dt I], [0, I]]: FP = F P, P = FP F^T + Q. */
  for (i = 0; i < 6; ++i)
    for (j = 0; j < 6; ++j) FP[i][j] = k->P[i][j] + (i < 3 ? dt * k->P[i + 3][j] : 0.0);
  for (i = 0; i < 6; ++i)
    for (j = 0; j < 6; ++j) P[i][j] = FP[i][j] + (j < 3 ? dt * FP[i][j + 3] : 0.0);
  for (m = 0; m < 3; ++m) {
    P[m][m] += q * dt * dt * dt / 3.0;
    P[m][m + 3] += q * dt * dt / 2.0;
    P[m + 3][m] += q * dt * dt / 2.0;
    P[m + 3][m + 3] += q * dt;
  }
  /* element by element: GCC 12 at -O3 misreads a memcpy of the 2-D array (-Wstringop-overflow) */
  for (i = 0; i < 6; ++i)
    for (j = 0; j < 6; ++j) k->P[i][j] = P[i][j];
}

double tf_kf_update(tf_kf* k, const double z[3], double Rm[3][3]) {
  double S[3][3], Si[3][3], K[6][3], y[3], Sy[3], P[6][6], nis;
  int i, j, m;
  for (i = 0; i < 3; ++i) {
    y[i] = z[i] - k->x[i];
    for (j = 0; j < 3; ++j) S[i][j] = k->P[i][j] + Rm[i][j];
  }
  if (!tf_m_inv(Si, S)) return -1;
  tf_m_vec(Sy, Si, y);
  nis = tf_v_dot(y, Sy);
  for (i = 0; i < 6; ++i)
    for (j = 0; j < 3; ++j) K[i][j] = k->P[i][0] * Si[0][j] + k->P[i][1] * Si[1][j] + k->P[i][2] * Si[2][j];
  for (i = 0; i < 6; ++i) k->x[i] += K[i][0] * y[0] + K[i][1] * y[1] + K[i][2] * y[2];
  /* P = P - K H P (H = [I 0]: H P is P's first three rows), then symmetrised. */
  for (i = 0; i < 6; ++i)
    for (j = 0; j < 6; ++j) {
      double s = 0;
      for (m = 0; m < 3; ++m) s += K[i][m] * k->P[m][j];
      P[i][j] = k->P[i][j] - s;
    }
  for (i = 0; i < 6; ++i)
    for (j = 0; j < 6; ++j) k->P[i][j] = 0.5 * (P[i][j] + P[j][i]);
  return nis;
}

/* ---- clock offset ---- */

void tf_clock_init(tf_clock* c) {
  memset(c, 0, sizeof *c);
}

int tf_clock_sample(tf_clock* c, int64_t t1, int64_t t2, int64_t t3, int64_t t4) {
  const int64_t rtt = (t4 - t1) - (t3 - t2);
  const double theta = 0.5 * ((double)(t2 - t1) + (double)(t3 - t4));
  int n, k;
  double st = 0, sy = 0, stt = 0, sty = 0, tm, ym;
  if (rtt < 0 || rtt > 2000000000) return 0;
  if (c->samples > 0 && t4 <= c->t_ns) return 0;
  c->rtt_ns = rtt;
  c->ts[c->samples % TF_CLOCK_WINDOW] = t4;
  c->theta[c->samples % TF_CLOCK_WINDOW] = theta;
  ++c->samples;
  c->t_ns = t4;
  n = c->samples < TF_CLOCK_WINDOW ? c->samples : TF_CLOCK_WINDOW;
  /* Times relative to the newest sample (s), offsets in ns. */
  for (k = 0; k < n; ++k) {
    const double t = (double)(c->ts[k] - t4) * 1e-9;
    st += t;
    sy += c->theta[k];
  }
  tm = st / n;
  ym = sy / n;
  for (k = 0; k < n; ++k) {
    const double t = (double)(c->ts[k] - t4) * 1e-9 - tm;
    stt += t * t;
    sty += t * (c->theta[k] - ym);
  }
  c->rate = (n >= TF_CLOCK_MIN_RATE && stt > 0) ? sty / stt * 1e-9 : 0.0; /* ns per ns */
  c->offset_ns = ym + c->rate * 1e9 * (0.0 - tm);
  return 1;
}

int64_t tf_clock_leader(const tf_clock* c, int64_t t_ns) {
  const double off = c->offset_ns + c->rate * (double)(t_ns - c->t_ns);
  return t_ns + (int64_t)llround(off);
}

/* ---- thrusters ---- */

static const double kCornerSign[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};

void tf_rcs_geometry(const tf_rcs* r, int j, double dir[3], double torque[3]) {
  const int k = j / 4, kind = j % 4;
  double p[3];
  const double px = kCornerSign[k][0] * r->arm, py = kCornerSign[k][1] * r->arm;
  const double s = 1.0 / sqrt(2.0);
  tf_v_set(p, px - r->com[0], py - r->com[1], r->z - r->com[2]);
  switch (kind) {
    case 0:
      tf_v_set(dir, 0, 0, 1);
      break;
    case 1:
      tf_v_set(dir, 0, 0, -1);
      break;
    case 2: /* counter-clockwise: (-y, x) / |.| */
      tf_v_set(dir, -kCornerSign[k][1] * s, kCornerSign[k][0] * s, 0);
      break;
    default:
      tf_v_set(dir, kCornerSign[k][1] * s, -kCornerSign[k][0] * s, 0);
      break;
  }
  tf_v_cross(torque, p, dir);
}

double tf_rcs_allocate(const tf_rcs* r, const double F[3], const double tau[3], double u[8]) {
  const double a = r->arm, h = r->z - r->com[2];
  const double s = 1.0 / sqrt(2.0);
  /* The tangential pairs give Fx, Fy, tau_z and, through the height h below the centre of mass,
   * tau_x = -h Fy and tau_y = h Fx; the z pairs give Fz and the rest of tau_x and tau_y. The rows
   * of each 3x4 map are orthogonal, so the minimum-norm solution is a sum of scaled rows. */
  const double tx = tau[0] + h * F[1], ty = tau[1] - h * F[0];
  double peak = 0, scale = 1;
  int k;
  for (k = 0; k < 4; ++k) {
    const double px = kCornerSign[k][0] * a, py = kCornerSign[k][1] * a;
    const double tkx = -kCornerSign[k][1] * s, tky = kCornerSign[k][0] * s;
    u[k] = F[2] / 4 + py * tx / (4 * a * a) - px * ty / (4 * a * a);
    u[4 + k] = tkx * F[0] / 2 + tky * F[1] / 2 + tau[2] / (4 * a * sqrt(2.0));
  }
  for (k = 0; k < 8; ++k)
    if (fabs(u[k]) > peak) peak = fabs(u[k]);
  if (peak > r->thrust) {
    scale = r->thrust / peak;
    for (k = 0; k < 8; ++k) u[k] *= scale;
  }
  return scale;
}

void tf_rcs_modulate(tf_rcs* r, const double u[8], double on[16], double F_avg[3], double tau_avg[3]) {
  const double t_max = r->period_s - r->extra_s - 0.010; /* the thrust tail ends inside the period */
  const double i_min = r->thrust * r->min_on_s;
  int k, j;
  for (j = 0; j < 16; ++j) on[j] = 0;
  tf_v_set(F_avg, 0, 0, 0);
  tf_v_set(tau_avg, 0, 0, 0);
  for (k = 0; k < 8; ++k) {
    /* Pair k: z pairs (k < 4) use thrusters 4k (+) and 4k + 1 (-); tangential pairs 4(k-4) + 2
     * (+, counter-clockwise) and 4(k-4) + 3 (-). */
    const int base = k < 4 ? 4 * k : 4 * (k - 4) + 2;
    double t;
    r->acc[k] += u[k] * r->period_s;
    if (fabs(r->acc[k]) < i_min) continue;
    t = fabs(r->acc[k]) / r->thrust;
    if (t > t_max) t = t_max;
    j = r->acc[k] > 0 ? base : base + 1;
    r->acc[k] -= (r->acc[k] > 0 ? 1 : -1) * t * r->thrust;
    on[j] = t;
  }
  for (j = 0; j < 16; ++j) {
    double dir[3], tq[3];
    if (on[j] <= 0) continue;
    tf_rcs_geometry(r, j, dir, tq);
    for (k = 0; k < 3; ++k) {
      F_avg[k] += dir[k] * r->thrust * on[j] / r->period_s;
      tau_avg[k] += tq[k] * r->thrust * on[j] / r->period_s;
    }
    r->impulse_total += r->thrust * on[j];
  }
}

/* ---- reaction wheels ---- */

static const double kWheelSign[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};

void tf_wheel_axis(int i, double a[3]) {
  const double s = 1.0 / sqrt(3.0);
  tf_v_set(a, kWheelSign[i][0] * s, kWheelSign[i][1] * s, s);
}

void tf_wheel_commands(const double tau_body[3], double null_torque, double max_torque, double out[4]) {
  /* A A^T = (4/3) I for the pyramid, so tau = -(3/4) A^T tau_body gives -A tau = tau_body. The
   * null space of A is (1, -1, 1, -1) / 2. */
  static const double kNull[4] = {0.5, -0.5, 0.5, -0.5};
  double body[4], peak = 0, scale = 1;
  int i;
  for (i = 0; i < 4; ++i) {
    double a[3];
    tf_wheel_axis(i, a);
    body[i] = -0.75 * tf_v_dot(a, tau_body);
  }
  for (i = 0; i < 4; ++i) {
    const double n = fabs(kNull[i] * null_torque);
    if (fabs(body[i]) + n > peak) peak = fabs(body[i]) + n;
  }
  if (peak > max_torque) scale = max_torque / peak;
  for (i = 0; i < 4; ++i) out[i] = scale * (body[i] + kNull[i] * null_torque);
}

void tf_wheel_momentum(const double speed[4], double inertia, double h[3]) {
  int i;
  tf_v_set(h, 0, 0, 0);
  for (i = 0; i < 4; ++i) {
    double a[3];
    tf_wheel_axis(i, a);
    h[0] += inertia * speed[i] * a[0];
    h[1] += inertia * speed[i] * a[1];
    h[2] += inertia * speed[i] * a[2];
  }
}
