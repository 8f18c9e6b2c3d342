/* The flight software's transcendental functions: sin, cos, atan2 and exp written in
 * plain IEEE-754 double arithmetic (+, -, *, / and exact conversions; no libm call, no FPU
 * instruction beyond those), so a program computes the same bits on every target it is built for:
 * the host (x86-64) and the flight processor (32-bit big-endian PowerPC), thread, process or
 * qemu-ppc alike. The C library's versions differ between targets (the host's glibc picks an FMA
 * variant at run time on CPUs that have it; the PowerPC one is another build of other code) and the
 * PowerPC glibc's sin, cos and atan2 execute an ISA 3.0 instruction (mffscrni, which a real
 * pre-POWER9 CPU decodes as mffs) that qemu-ppc's 32-bit CPUs refuse with SIGILL.
 *
 * Include this instead of <math.h>: it includes <math.h> and then names sin, cos, atan2 and exp
 * the functions below, so the program's code is unchanged. The rest of <math.h> that flight
 * software uses (sqrt, fabs, floor, ceil, lround, llround) is exact in IEEE arithmetic and gives
 * the same bits everywhere. Bit identity across targets also needs every FSW file compiled with
 * -ffp-contract=off (no fused multiply-add: the PowerPC FPU has fmadd) and no -ffast-math; the
 * build sets both for the host and the PowerPC (fsw/CMakeLists.txt, cmake/fsw-ppc).
 *
 * Accuracy (fsw/tests/fsw_math_test.c against the C library over 2 million arguments each): within
 * 2 ulp; sin and cos for |x| < 2^50 rad (beyond, NaN: flight software has no business there).
 * C99 Annex F special values (NaN, infinities, signed zeros) as the C library gives them. */
#ifndef FSW_MATH_H
#define FSW_MATH_H

#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif

double fsw_sin(double x);
double fsw_cos(double x);
double fsw_atan2(double y, double x);
double fsw_exp(double x);

#ifdef __cplusplus
}
#endif

#ifndef FSW_MATH_NO_RENAME
#define sin fsw_sin
#define cos fsw_cos
#define atan2 fsw_atan2
#define exp fsw_exp
#endif

#endif /* FSW_MATH_H */
