/* sin, cos, atan2 and exp for flight software in plain IEEE-754 double arithmetic (fsw_math.h):
 * the same bits on every target. Range reduction by exact products (26-bit pieces of pi/2 and of
 * the quadrant number, Knuth's two-sum for the running difference), then Taylor polynomials on
 * the reduced argument (|r| <= pi/4 for sin/cos, |v| <= 1/8 for atan, |r| <= ln2/2 for exp), with
 * the reduced argument's low part carried into the result. The constants are the correctly
 * rounded values (computed with 400-bit arithmetic), written as hexadecimal floating literals so
 * no decimal conversion can differ. */
#define FSW_MATH_NO_RENAME
#include "fsw_math.h"

#include <float.h>
#include <stdint.h>
#include <string.h>

#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
#error "fsw_math needs double expressions evaluated in double (FLT_EVAL_METHOD 0: SSE2, PowerPC)"
#endif
#if defined(__FAST_MATH__)
#error "fsw_math must not be built with -ffast-math (it relies on IEEE rounding of every operation)"
#endif

static uint64_t bits_of(double x) {
  uint64_t u;
  memcpy(&u, &x, sizeof u);
  return u;
}
static double from_bits(uint64_t u) {
  double x;
  memcpy(&x, &u, sizeof x);
  return x;
}
/* 2^k, -1022 <= k <= 1023. */
static double pow2(int k) {
  return from_bits((uint64_t)(k + 1023) << 52);
}
static double absd(double x) {
  return from_bits(bits_of(x) & 0x7fffffffffffffffULL);
}
static int negative(double x) { /* sign bit: -0 too */
  return (int)(bits_of(x) >> 63);
}
/* s = fl(a + b), *e = a + b - s exactly (two-sum). */
static double two_sum(double a, double b, double* e) {
  const double s = a + b;
  const double bb = s - a;
  *e = (a - (s - bb)) + (b - bb);
  return s;
}

static const double kPiHi = 0x1.921fb54442d18p+1, kPiLo = 0x1.1a62633145c07p-53;
static const double kPio2Hi = 0x1.921fb54442d18p+0, kPio2Lo = 0x1.1a62633145c07p-54;
static const double kPio4 = 0x1.921fb54442d18p-1;
static const double kInvPio2 = 0x1.45f306dc9c883p-1;
/* pi/2 in 26-bit pieces (130 bits): each times a 26-bit integer is exact. */
static const double kPio2Piece[5] = {0x1.921fb50000000p+0, 0x1.110b460000000p-26, 0x1.1a62630000000p-54,
                                     0x1.8a2e030000000p-81, 0x1.c1cd128000000p-107};

/* sin(r + lo), |r| <= pi/4 (+ a rounding), 1/3! .. 1/17! with alternating signs. */
static double ksin(double r, double lo) {
  const double z = r * r, v = z * r;
  const double p =
      0x1.1111111111111p-7 +
      z * (-0x1.a01a01a01a01ap-13 +
           z * (0x1.71de3a556c734p-19 + z * (-0x1.ae64567f544e4p-26 +
                                             z * (0x1.6124613a86d09p-33 + z * (-0x1.ae7f3e733b81fp-41 +
                                                                               z * 0x1.952c77030ad4ap-49)))));
  return r + (lo * (1.0 - 0.5 * z) + v * (-0x1.5555555555555p-3 + z * p));
}

/* cos(r + lo), |r| <= pi/4 (+ a rounding), 1/4! .. 1/18!. */
static double kcos(double r, double lo) {
  const double z = r * r, hz = 0.5 * z, w = 1.0 - hz;
  const double p = z * z *
                   (0x1.5555555555555p-5 +
                    z * (-0x1.6c16c16c16c17p-10 +
                         z * (0x1.a01a01a01a01ap-16 +
                              z * (-0x1.27e4fb7789f5cp-22 +
                                   z * (0x1.1eed8eff8d898p-29 +
                                        z * (-0x1.93974a8c07c9dp-37 +
                                             z * (0x1.ae7f3e733b81fp-45 + z * -0x1.6827863b97d97p-53)))))));
  return w + (((1.0 - w) - hz) + (p - r * lo));
}

static double quadrant(int n, double r, double lo, int cosine) {
  switch ((n + cosine) & 3) {
    case 0:
      return ksin(r, lo);
    case 1:
      return kcos(r, lo);
    case 2:
      return -ksin(r, lo);
    default:
      return -kcos(r, lo);
  }
}

/* ax = n pi/2 + *r + *lo for pi/4 < ax < 2^50, |*r| <= pi/4 (+ a rounding); returns n mod 4. */
static int reduce(double ax, double* r, double* lo) {
  const double fn = (double)(int64_t)(ax * kInvPio2 + 0.5);   /* nearest n (ax * 2/pi < 2^50: + 0.5 exact) */
  const double fh = (double)(int64_t)(fn * 0x1p-26) * 0x1p26; /* fn = fh + fl, each <= 26 significant bits */
  const double fl = fn - fh;
  double s = ax, acc = 0, e;
  int i;
  for (i = 0; i < 5; ++i) {
    s = two_sum(s, -(fh * kPio2Piece[i]), &e);
    acc += e;
    s = two_sum(s, -(fl * kPio2Piece[i]), &e);
    acc += e;
  }
  *r = two_sum(s, acc, lo);
  return (int)((int64_t)fl & 3);
}

double fsw_sin(double x) {
  const double ax = absd(x);
  double r, lo, s;
  int n;
  if (!(ax < 0x1p50)) return NAN; /* NaN, infinity, or out of the domain */
  if (ax < 0x1p-27) return x;     /* x^3/6 below half an ulp */
  if (ax <= kPio4) return ksin(x, 0.0);
  n = reduce(ax, &r, &lo);
  s = quadrant(n, r, lo, 0);
  return negative(x) ? -s : s;
}

double fsw_cos(double x) {
  const double ax = absd(x);
  double r, lo;
  int n;
  if (!(ax < 0x1p50)) return NAN;
  if (ax < 0x1p-27) return 1.0;
  if (ax <= kPio4) return kcos(ax, 0.0);
  n = reduce(ax, &r, &lo);
  return quadrant(n, r, lo, 1);
}

/* atan(u) = *hi + *lo for 0 <= u <= 1: atan(c) + atan((u - c) / (1 + u c)), c = k/4 nearest u, the
 * second by its series to v^19 (|v| <= 1/8). */
static void katan01(double u, double* hi, double* lo) {
  static const double kAtanHi[5] = {0.0, 0x1.f5b75f92c80ddp-3, 0x1.dac670561bb4fp-2, 0x1.4978fa3269ee1p-1,
                                    0x1.921fb54442d18p-1};
  static const double kAtanLo[5] = {0.0, 0x1.8ab6e3cf7afbdp-57, 0x1.a2b7f222f65e2p-56, 0x1.2419a87f2a458p-56,
                                    0x1.1a62633145c07p-55};
  const int k = (int)(u * 4.0 + 0.5);
  const double c = 0.25 * k;
  const double v = (u - c) / (1.0 + u * c);
  const double z = v * v;
  const double p =
      z * (-0x1.5555555555555p-2 +
           z * (0x1.999999999999ap-3 +
                z * (-0x1.2492492492492p-3 +
                     z * (0x1.c71c71c71c71cp-4 +
                          z * (-0x1.745d1745d1746p-4 +
                               z * (0x1.3b13b13b13b14p-4 +
                                    z * (-0x1.1111111111111p-4 +
                                         z * (0x1.e1e1e1e1e1e1ep-5 + z * -0x1.af286bca1af28p-5))))))));
  *hi = kAtanHi[k];
  *lo = kAtanLo[k] + (v + v * p);
}

double fsw_atan2(double y, double x) {
  const double ax = absd(x), ay = absd(y);
  const int yneg = negative(y), xneg = negative(x);
  double h, l, e, r;
  if (x != x || y != y) return x + y;
  if (ay == 0.0) {
    r = xneg ? kPiHi : 0.0;
  } else if (ax == 0.0 || (ay == INFINITY && ax != INFINITY)) {
    r = kPio2Hi;
  } else if (ax == INFINITY) {
    r = ay == INFINITY ? (xneg ? 3 * kPio4 : kPio4) : (xneg ? kPiHi : 0.0);
  } else {
    if (ay <= ax) {
      katan01(ay / ax, &h, &l);
    } else {
      double ah, al;
      katan01(ax / ay, &ah, &al);
      h = two_sum(kPio2Hi, -ah, &e);
      l = e + (kPio2Lo - al);
    }
    if (xneg) {
      const double hh = two_sum(kPiHi, -h, &e);
      l = e + (kPiLo - l);
      h = hh;
    }
    r = h + l;
  }
  return yneg ? -r : r;
}

double fsw_exp(double x) {
  static const double kLn2Hi = 0x1.62e42fee00000p-1, kLn2Lo = 0x1.a39ef35793c76p-33;
  static const double kInvLn2 = 0x1.71547652b82fep+0;
  double y, hi, lo, r, c, p, e;
  int k;
  if (x != x) return x + x;
  if (x > 0x1.62e42fefa39efp+9) return INFINITY; /* above ln(DBL_MAX) */
  if (x < -746.0) return 0.0;                    /* below ln(2^-1075) */
  if (absd(x) < 0x1p-54) return 1.0 + x;
  y = x * kInvLn2;
  k = (int)(y < 0 ? y - 0.5 : y + 0.5);
  hi = x - k * kLn2Hi; /* exact: k has <= 11 bits, kLn2Hi 32 */
  lo = k * kLn2Lo;
  r = hi - lo;
  c = (hi - r) - lo; /* r + c = x - k ln2 to double-double accuracy */
  p = r * r *
      (0x1.0000000000000p-1 +
       r * (0x1.5555555555555p-3 +
            r * (0x1.5555555555555p-5 +
                 r * (0x1.1111111111111p-7 +
                      r * (0x1.6c16c16c16c17p-10 +
                           r * (0x1.a01a01a01a01ap-13 +
                                r * (0x1.a01a01a01a01ap-16 +
                                     r * (0x1.71de3a556c734p-19 +
                                          r * (0x1.27e4fb7789f5cp-22 +
                                               r * (0x1.ae64567f544e4p-26 +
                                                    r * (0x1.1eed8eff8d898p-29 +
                                                         r * 0x1.6124613a86d09p-33)))))))))));
  e = 1.0 + (r + (c + (c * r + p)));
  if (k < -1021) return e * pow2(k + 1000) * 0x1p-1000; /* one rounding, in the subnormal range */
  if (k > 1023) return e * 2.0 * pow2(k - 1);
  return e * pow2(k);
}
