/*
 * The simulator's sine and cosine (firmware_sim: every plant kernel, scalar and batched).
 *
 * Why not libm: the batched closed loop (batch_loop.c) steps many plants in one loop
 * the compiler vectorizes across plants, and a call to libm's sin stops that; the
 * scalar simulator must give the same numbers bit for bit, so both use these. They are
 * plain IEEE double arithmetic (no branch, no table, no libm call), so a vectorized and
 * a scalar evaluation are identical under -ffp-contract=off.
 *
 * Method: k = x * 2/pi rounded to the nearest integer (adding and subtracting 1.5 * 2^52),
 * r = x - k pi/2 with pi/2 split into two 33-bit parts and a remainder (the products with
 * the first two are exact for |k| < 2^20), then the Taylor series of sin and cos on
 * |r| <= pi/4 to the r^17 and r^18 terms (truncation below 1e-19), and the quadrant k mod 4
 * picks sin or cos and the sign by multiplication (exact: a factor is 0, 1 or -1).
 * Measured against glibc: at most 1 ulp apart for |x| <= 100 rad and 2 ulp to 1e6 rad
 * (tests/simulator/test_cg_math.py); past 2^20 pi/2 (1.6e6 rad) the reduction loses accuracy
 * (a plant angle is far inside). Finite x only (|x| < 2^50).
 *
 * CG_INLINE: the plant functions are inlined into the batched loop so that its body is
 * straight-line code over one plant.
 */
#ifndef CG_MATH_H
#define CG_MATH_H

#if defined(__GNUC__)
#define CG_INLINE static inline __attribute__((always_inline))
#else
#define CG_INLINE static inline
#endif

/* x rounded to the nearest integer, ties to even (|x| < 2^51; the default rounding mode). */
CG_INLINE double cg_round(double x)
{
    const double m = 6755399441055744.0;   /* 1.5 * 2^52 */
    return (x + m) - m;
}

/* sin(x + q pi/2) for the reduced argument r of x and an extra quarter-turn count. */
CG_INLINE double cg_sin_quadrant(double x, int extra)
{
    const double k = cg_round(x * 0.6366197723675814);
    const double r = ((x - k * 1.5707963267341256) - k * 6.077100506303966e-11) - k * 2.0222662487959506e-21;
    const double r2 = r * r;
    const double s = r + r * r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (1.0 / 362880.0
                     + r2 * (-1.0 / 39916800.0 + r2 * (1.0 / 6227020800.0 + r2 * (-1.0 / 1307674368000.0
                     + r2 * (1.0 / 355687428096000.0))))))));
    const double c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (1.0 / 40320.0
                     + r2 * (-1.0 / 3628800.0 + r2 * (1.0 / 479001600.0 + r2 * (-1.0 / 87178291200.0
                     + r2 * (1.0 / 20922789888000.0))))))));
    /* k mod 4 in 0..3: floor(k / 4) is k / 4 - 0.375 rounded (no tie for an integer k). */
    const int q = (int)(k - 4.0 * cg_round(k * 0.25 - 0.375)) + extra;
    const double odd = (double)(q & 1);
    const double v = s * (1.0 - odd) + c * odd;
    return v * (double)(1 - (q & 2));
}

CG_INLINE double cg_sin(double x) { return cg_sin_quadrant(x, 0); }
CG_INLINE double cg_cos(double x) { return cg_sin_quadrant(x, 1); }

#endif
