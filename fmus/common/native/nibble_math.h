/* Math helpers of the generated equations.
 *
 * nibble_pow2(x) is pow(x, 2.0) -- what Python's x**2 computes -- at the cost of a product in
 * nearly every case. The C library's pow is not always the correctly rounded square: glibc's
 * (and musl's, both from ARM's optimized-routines) is within 0.54 ulp of the exact value, so for
 * ~0.1 % of arguments it differs from x * x in the last bit. The exact square is hi + lo with
 * hi = x * x and lo from Dekker's product; when lo is at most 0.45 ulp of hi away from it, hi is
 * the only double within 0.54 ulp of the exact value, so pow returns hi too. Otherwise (x^2 close
 * to a rounding midpoint, or near the ends of the double range) it calls pow. The generated C
 * therefore equals the Python generated code bit for bit, and does not pay pow's ~20 ns per
 * square (a quarter of the tire's step).
 */
#ifndef NIBBLE_MATH_H
#define NIBBLE_MATH_H

#include "nibble_symbols.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

/* The constants sympy's C printer writes (POSIX, not C99), to the digits of glibc's math.h. */
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#ifndef M_SQRT2
#define M_SQRT2 1.41421356237309504880
#endif
#ifndef M_E
#define M_E 2.7182818284590452354
#endif

static inline double nibble_pow2(double x)
{
    const double hi = x * x;
    if (x == 0.0)
        return hi; /* pow(+-0, 2) = +0 */
    uint64_t bits;
    memcpy(&bits, &hi, sizeof bits);
    const uint64_t exponent = bits & 0x7ff0000000000000u;
    /* well inside the normal range: no overflow in the splitting, no underflow in xl * xl */
    if (exponent < 0x07f0000000000000u || exponent >= 0x7fe0000000000000u)
        return pow(x, 2.0);
    /* Dekker: x = xh + xl with 26-bit halves, so every partial product below is exact */
    const double split = 134217729.0 * x; /* 2^27 + 1 */
    const double xh = split - (split - x);
    const double xl = x - xh;
    const double lo = ((xh * xh - hi) + 2.0 * xh * xl) + xl * xl;
    double power_of_two;
    memcpy(&power_of_two, &exponent, sizeof power_of_two);
    /* below a power of two the neighbour is only half an ulp away: a tighter margin there */
    const double margin = (bits & 0x000fffffffffffffu) == 0 ? 0.2 : 0.45;
    if (fabs(lo) <= margin * power_of_two * 0x1p-52)
        return hi;
    return pow(x, 2.0);
}

#endif /* NIBBLE_MATH_H */
