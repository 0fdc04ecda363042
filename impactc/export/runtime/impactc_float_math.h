/* impactc: libm's functions of a float, for single-precision builds.
 *
 * C99's <tgmath.h> would pick sinf for sin of a float, but newlib's cannot be used (its
 * type-generic macros need the complex functions it lacks), and CasADi's generated code calls
 * sin, cos, sqrt, ... by their double names. In a single-precision build every file of the
 * controller includes this header (the Makefile passes it to CasADi's with -include), so that
 * each of those calls is the float function and no operation falls back to double: on a
 * Cortex-M4F a double is a library call. */
#ifndef IMPACTC_FLOAT_MATH_H
#define IMPACTC_FLOAT_MATH_H

#include <math.h>

#define sin(x) sinf(x)
#define cos(x) cosf(x)
#define tan(x) tanf(x)
#define asin(x) asinf(x)
#define acos(x) acosf(x)
#define atan(x) atanf(x)
#define atan2(y, x) atan2f(y, x)
#define sinh(x) sinhf(x)
#define cosh(x) coshf(x)
#define tanh(x) tanhf(x)
#define asinh(x) asinhf(x)
#define acosh(x) acoshf(x)
#define atanh(x) atanhf(x)
#define exp(x) expf(x)
#define expm1(x) expm1f(x)
#define log(x) logf(x)
#define log10(x) log10f(x)
#define log1p(x) log1pf(x)
#define sqrt(x) sqrtf(x)
#define cbrt(x) cbrtf(x)
#define pow(x, y) powf(x, y)
#define hypot(x, y) hypotf(x, y)
#define fabs(x) fabsf(x)
#define floor(x) floorf(x)
#define ceil(x) ceilf(x)
#define round(x) roundf(x)
#define trunc(x) truncf(x)
#define fmod(x, y) fmodf(x, y)
#define fmin(x, y) fminf(x, y)
#define fmax(x, y) fmaxf(x, y)
#define erf(x) erff(x)
#define erfc(x) erfcf(x)
#define copysign(x, y) copysignf(x, y)

#endif
