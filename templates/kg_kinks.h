/*
 * kanegen functions with a kink or a jump -- |x|, min, max, sign -- for both scalar types,
 * included from templates/ by kg_tree.h (once per scalar type: no include guard on the
 * functions; KG_SCALAR / KG_FN as there). The joint laws with a kink (a quadratic damper's
 * |u| u, a backlash's clip, a bilinear spring's min) are printed as KG_ABS, KG_MIN, KG_MAX,
 * KG_SIGN (kanegen/codegen/printer.py) in code compiled for both types.
 *
 * C's fabs, fmin, fmax and comparisons have no complex counterpart that is analytic, and the
 * complex-step copy (exact Jacobians, linear matrices) must carry the derivative of the branch
 * taken: these compare real parts, so the real part of a result is the real function's value,
 * and the imaginary part follows the branch. At a tie of the real parts (a kink exactly at the
 * point) they compare the imaginary parts: for a step h > 0 the branch that holds just above
 * the point, i.e. the one-sided derivative on the side of increasing argument -- the slope a
 * linearisation at a kink takes (a bilinear spring at its rest: the q >= rest side; a gap with
 * zero width: no slope). For real arguments (imaginary parts 0) these are plain comparisons.
 * sign has derivative 0 and is sign(0) = 0 at a tie, as the real function.
 */
#ifndef KG_KINKS_H
#define KG_KINKS_H
#define KG_ABS(x) KG_FN(kink_abs)(x)
#define KG_MIN(a, b) KG_FN(kink_min)(a, b)
#define KG_MAX(a, b) KG_FN(kink_max)(a, b)
#define KG_SIGN(x) KG_FN(kink_sign)(x)
/* the functions a generalized force may apply to its coordinate's q and u that have no KG_
   macro in the model's .c files: C's complex function for a complex argument (the complex
   step's derivative kept), the real one otherwise; atan2 below */
#define KG_ASIN(x) _Generic((x), double complex: casin, default: asin)(x)
#define KG_ACOS(x) _Generic((x), double complex: cacos, default: acos)(x)
#define KG_ATAN(x) _Generic((x), double complex: catan, default: atan)(x)
#define KG_SINH(x) _Generic((x), double complex: csinh, default: sinh)(x)
#define KG_COSH(x) _Generic((x), double complex: ccosh, default: cosh)(x)
#define KG_ATAN2(y, x) KG_FN(fn_atan2)(y, x)
#endif

/* a above b: by real part, at a tie by imaginary part (the complex step's side) */
static inline int KG_FN(kink_above)(KG_SCALAR a, KG_SCALAR b)
{
    return creal(a) > creal(b) || (creal(a) == creal(b) && cimag(a) > cimag(b));
}

static inline KG_SCALAR KG_FN(kink_max)(KG_SCALAR a, KG_SCALAR b)
{
    return KG_FN(kink_above)(b, a) ? b : a;
}

static inline KG_SCALAR KG_FN(kink_min)(KG_SCALAR a, KG_SCALAR b)
{
    return KG_FN(kink_above)(b, a) ? a : b;
}

/* |x| = max(x, -x) */
static inline KG_SCALAR KG_FN(kink_abs)(KG_SCALAR x)
{
    return KG_FN(kink_above)(-x, x) ? -x : x;
}

static inline KG_SCALAR KG_FN(kink_sign)(KG_SCALAR x)
{
    return (KG_SCALAR)((creal(x) > 0) - (creal(x) < 0));
}

/* atan2(y, x) of the real parts, with the complex step's first-order part (x dy - y dx) /
   (x^2 + y^2) (no complex atan2 in C; the angle's branch cut is the real function's) */
static inline KG_SCALAR KG_FN(fn_atan2)(KG_SCALAR y, KG_SCALAR x)
{
    const double yr = creal(y), xr = creal(x), r2 = xr * xr + yr * yr;
    KG_SCALAR out = atan2(yr, xr);
    if (r2 > 0 && (cimag(y) != 0 || cimag(x) != 0))
        out += (KG_SCALAR)((xr * cimag(y) - yr * cimag(x)) / r2 * _Complex_I);
    return out;
}
