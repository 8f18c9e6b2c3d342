/* fsw_math (fsw/hal/fsw_math.h) against the C library: the largest error in ulps of sin, cos,
 * atan2 and exp over 2 million pseudo-random arguments each (FSW-sized ranges and wide ones), the
 * special values of C99 Annex F, and a digest of every result. The digest is what makes the
 * functions portable: the same on the host and on the PowerPC build under qemu-ppc (the ctest
 * fsw_math_same_bits_on_powerpc compares the two). The bound: 2 ulp from the C library (itself
 * within 1 ulp of the truth). Prints "digest HEX" and "max_ulp NAME X"; exit 1 on a failure.
 * --digest-only skips the comparison with the C library (the PowerPC glibc's sin, cos and atan2
 * do not run under qemu-ppc); a number after it sets how many arguments (default 2 million). */
#define FSW_MATH_NO_RENAME
#include "fsw_math.h"

#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static uint64_t g_state = 0x9E3779B97F4A7C15ULL;
static uint64_t next_u64(void) {
  g_state ^= g_state << 13;
  g_state ^= g_state >> 7;
  g_state ^= g_state << 17;
  return g_state;
}
static double uniform(double a, double b) {
  return a + (b - a) * (double)(next_u64() >> 11) * 0x1p-53;
}
static uint64_t bits(double d) {
  uint64_t b;
  memcpy(&b, &d, sizeof b);
  return b;
}
/* Distance in representable doubles (same sign assumed; both finite). */
static double ulps(double got, double want) {
  int64_t a = (int64_t)bits(got), b = (int64_t)bits(want);
  if (a < 0) a = INT64_MIN - a;
  if (b < 0) b = INT64_MIN - b;
  return a > b ? (double)(a - b) : (double)(b - a);
}

static uint64_t g_digest = 14695981039346656037ULL;
static void mix(double d) {
  g_digest = (g_digest ^ bits(d)) * 1099511628211ULL;
}

static int g_failures = 0;
static void same(const char* what, double got, double want) {
  if (bits(got) != bits(want) && !(got != got && want != want)) {
    printf("FAIL %s: %a, expected %a\n", what, got, want);
    ++g_failures;
  }
}

int main(int argc, char** argv) {
  const int compare = !(argc > 1 && strcmp(argv[1], "--digest-only") == 0);
  const long count = argc > 2 ? strtol(argv[2], NULL, 10) : 2000000;
  double worst[4] = {0, 0, 0, 0};
  static const char* const names[4] = {"sin", "cos", "atan2", "exp"};
  long i;
  int k;
  for (i = 0; i < count; ++i) {
    /* A quarter of the arguments in wide ranges, the rest where flight software lives. */
    const int wide = (i & 3) == 0;
    const double x = wide ? uniform(-1e6, 1e6) : uniform(-8, 8);
    const double ya = wide ? uniform(-1e3, 1e3) : uniform(-2, 2), xa = uniform(-2, 2);
    const double xe = wide ? uniform(-740, 709) : uniform(-10, 3);
    const double got[4] = {fsw_sin(x), fsw_cos(x), fsw_atan2(ya, xa), fsw_exp(xe)};
    for (k = 0; k < 4; ++k) mix(got[k]);
    if (compare) {
      const double want[4] = {sin(x), cos(x), atan2(ya, xa), exp(xe)};
      for (k = 0; k < 4; ++k) {
        const double u = ulps(got[k], want[k]);
        if (u > worst[k]) worst[k] = u;
      }
    }
  }
  /* Special values (C99 Annex F). */
  same("sin(-0)", fsw_sin(-0.0), -0.0);
  same("sin(inf)", fsw_sin(INFINITY), NAN);
  same("cos(0)", fsw_cos(0.0), 1.0);
  same("atan2(+0,-0)", fsw_atan2(0.0, -0.0), 0x1.921fb54442d18p+1);
  same("atan2(-0,+0)", fsw_atan2(-0.0, 0.0), -0.0);
  same("atan2(-0,-1)", fsw_atan2(-0.0, -1.0), -0x1.921fb54442d18p+1);
  same("atan2(1,0)", fsw_atan2(1.0, 0.0), 0x1.921fb54442d18p+0);
  same("atan2(-inf,inf)", fsw_atan2(-INFINITY, INFINITY), -0x1.921fb54442d18p-1);
  same("atan2(inf,-inf)", fsw_atan2(INFINITY, -INFINITY), 3 * 0x1.921fb54442d18p-1);
  same("atan2(1,-inf)", fsw_atan2(1.0, -INFINITY), 0x1.921fb54442d18p+1);
  same("atan2(1,1)", fsw_atan2(1.0, 1.0), 0x1.921fb54442d18p-1);
  same("exp(0)", fsw_exp(0.0), 1.0);
  same("exp(-inf)", fsw_exp(-INFINITY), 0.0);
  same("exp(inf)", fsw_exp(INFINITY), INFINITY);
  same("exp(710)", fsw_exp(710.0), INFINITY);
  same("exp(1)", fsw_exp(1.0), 0x1.5bf0a8b145769p+1);
  same("exp(-745)", fsw_exp(-745.0), 0x1p-1074);
  printf("digest %016" PRIx64 "\n", g_digest);
  if (compare)
    for (k = 0; k < 4; ++k) {
      printf("max_ulp %s %.0f\n", names[k], worst[k]);
      if (worst[k] > 2) {
        printf("FAIL %s: %.0f ulp from the C library (bound 2)\n", names[k], worst[k]);
        ++g_failures;
      }
    }
  return g_failures == 0 ? 0 : 1;
}
