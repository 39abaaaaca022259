/*
 * infmcm_functions.c -- AMPL external functions used by infmcm models.
 *
 * Built as a shared library by infmcm.native.library_path() and loaded by the
 * AMPL Solver Library (through PyNumero) or by Pyomo's ExternalFunction.  Every
 * function returns its value and, when the caller asks for them, its exact first
 * derivatives (al->derivs) and second derivatives (al->hes, the upper triangle
 * stored column by column: hes[i + j*(j+1)/2] = d2f / dra[i] dra[j], i <= j).
 *
 *   infmcm_atan2(y, x)     the angle of the point (x, y), in (-pi, pi], same
 *                          argument order as C's atan2 (first argument y).
 *                          At the origin (x == y == 0), where atan2 is not
 *                          differentiable, it returns 0 with all first and
 *                          second derivatives 0 (C's atan2 would return +-0 or
 *                          +-pi depending on the signs of the zeros).
 *   infmcm_erf(x)          the error function.
 *   infmcm_normal_cdf(x)   the standard normal distribution function
 *                          0.5 * erfc(-x / sqrt(2)), accurate in both tails.
 *
 * Only C99 <math.h> is used.
 */
#include <math.h>

#include "funcadd.h"

/* 2 / sqrt(pi) */
#define INFMCM_2_SQRTPI 1.12837916709551257389615890312154517
/* 1 / sqrt(2) */
#define INFMCM_SQRT1_2 0.707106781186547524400844362104849039
/* 1 / sqrt(2 pi) */
#define INFMCM_1_SQRT2PI 0.398942280401432677939946059934381868

static real infmcm_atan2(arglist *al)
{
    const real y = al->ra[0];
    const real x = al->ra[1];
    real h, c, s;

    if (x == 0.0 && y == 0.0) {
        /* Not differentiable at the origin: value 0, derivatives 0 (documented). */
        if (al->derivs) {
            al->derivs[0] = 0.0;
            al->derivs[1] = 0.0;
            if (al->hes) {
                al->hes[0] = 0.0;
                al->hes[1] = 0.0;
                al->hes[2] = 0.0;
            }
        }
        return 0.0;
    }

    if (al->derivs) {
        /* With h = |(x, y)|, c = x/h, s = y/h (no overflow or underflow in x*x + y*y):
         *   df/dy = x/h^2 = c/h                df/dx = -y/h^2 = -s/h
         *   d2f/dy2 = -2xy/h^4 = -2cs/h^2      d2f/dx2 = 2xy/h^4 = 2cs/h^2
         *   d2f/dydx = (y^2 - x^2)/h^4 = (s^2 - c^2)/h^2                       */
        h = hypot(x, y);
        c = x / h;
        s = y / h;
        al->derivs[0] = c / h;
        al->derivs[1] = -s / h;
        if (al->hes) {
            const real h2 = h * h;
            al->hes[0] = -2.0 * c * s / h2;          /* (y, y) */
            al->hes[1] = (s - c) * (s + c) / h2;     /* (y, x) */
            al->hes[2] = 2.0 * c * s / h2;           /* (x, x) */
        }
    }
    return atan2(y, x);
}

static real infmcm_erf(arglist *al)
{
    const real x = al->ra[0];

    if (al->derivs) {
        /* f' = 2/sqrt(pi) exp(-x^2),  f'' = -2 x f' */
        const real d1 = INFMCM_2_SQRTPI * exp(-x * x);
        al->derivs[0] = d1;
        if (al->hes)
            al->hes[0] = -2.0 * x * d1;
    }
    return erf(x);
}

static real infmcm_normal_cdf(arglist *al)
{
    const real x = al->ra[0];

    if (al->derivs) {
        /* f' = phi(x) = exp(-x^2/2)/sqrt(2 pi),  f'' = -x phi(x) */
        const real d1 = INFMCM_1_SQRT2PI * exp(-0.5 * x * x);
        al->derivs[0] = d1;
        if (al->hes)
            al->hes[0] = -x * d1;
    }
    /* erfc keeps full relative accuracy in the lower tail, where 1 + erf would not. */
    return 0.5 * erfc(-x * INFMCM_SQRT1_2);
}

void funcadd(AmplExports *ae)
{
    /* Real valued, fixed number of real arguments, no funcinfo. */
    addfunc("infmcm_atan2", (rfunc)infmcm_atan2, FUNCADD_REAL_VALUED, 2, 0);
    addfunc("infmcm_erf", (rfunc)infmcm_erf, FUNCADD_REAL_VALUED, 1, 0);
    addfunc("infmcm_normal_cdf", (rfunc)infmcm_normal_cdf, FUNCADD_REAL_VALUED, 1, 0);
}
