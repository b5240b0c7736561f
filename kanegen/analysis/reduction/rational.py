"""The full model's G(s) as a rational function num/den, where the order allows it.

**Exact** (Fraction arithmetic on the float matrices: det and adjugate evaluated at 2n+1
integer points and interpolated exactly) up to ``MAX_EXACT_DOF`` = 12 degrees of freedom; from
``scipy.signal.ss2tf`` of the frequency-scaled balanced state space up to ``MAX_FLOAT_STATES``
= 40 states, with the achieved accuracy measured against the pointwise evaluation and the
conversion **refused** when it is worse than ``RATIONAL_RTOL`` = 1e-6 (relative, on a frequency
grid) or above 40 states. Polynomial coefficients of a degree-2n characteristic polynomial
lose accuracy roughly as the spread of the poles to the power n: the 78-DOF seated human
(poles from 6 to 84 000 rad/s, degree 156) cannot be written as num/den in floating point at
all. The exact polynomials are truncated to the relative degree and the zero multiplicity at
s = 0 found from the series (structural zeros, see :mod:`.transfer`).

Coefficients are in s (rad/s); the accuracy grid spans the poles' |lambda| / 10 to 10 |lambda|
(converted to Hz for the evaluation).
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .errors import ReductionError
from .polynomials import (
    exact_det_solve,
    newton_interpolate,
    poly_add,
    poly_descending,
    poly_scale,
    poly_shift,
    to_fraction,
    trim,
)

MAX_EXACT_DOF = 12      # exact rational num/den up to this many degrees of freedom
MAX_FLOAT_STATES = 40   # ss2tf route up to this many states (accuracy is then measured)
RATIONAL_RTOL = 1e-6    # refuse a float num/den less accurate than this on a frequency grid


@dataclass
class Rational:
    """G(s) = num(s) / den(s). ``num``/``den``: float, highest power first (numpy/scipy
    convention); ``num_exact``/``den_exact``: ascending Fraction lists when ``exact``;
    ``rel_error``: measured max relative deviation from the pointwise evaluation."""
    num: np.ndarray
    den: np.ndarray
    exact: bool
    rel_error: float
    num_exact: list = None
    den_exact: list = None


def rational_form(tf, exact=None, max_exact_dof=MAX_EXACT_DOF,
                  max_states=MAX_FLOAT_STATES) -> Rational:
    """num/den of the TransferFunction ``tf``: exact, float (accuracy measured) or refused
    (see the module docstring). Uncached: :meth:`TransferFunction.rational` caches it."""
    if exact is None:
        exact = tf.n <= max_exact_dof
    if exact:
        if tf.n > max_exact_dof:
            raise ReductionError(f"exact num/den limited to {max_exact_dof} DOF "
                                 f"(model has {tf.n})")
        num, den = exact_polynomials(tf)
        res = Rational(poly_descending(num), poly_descending(den), True, 0.0, num, den)
    else:
        if tf.n_states > max_states:
            raise ReductionError(
                f"num/den of a {tf.n_states}-state transfer function would lose all "
                f"accuracy in floating point (limit {max_states} states); use the "
                "state space or the series route (reduce_cf(route='series'))")
        res = float_polynomials(tf)
    res.rel_error = _grid_error(tf, res)
    if not res.exact and res.rel_error > RATIONAL_RTOL:
        raise ReductionError(
            f"num/den from ss2tf is inaccurate (relative error {res.rel_error:.1e} > "
            f"{RATIONAL_RTOL:g} on a frequency grid); the polynomial coefficients cannot "
            "represent this model - use the series route")
    return res


def _grid_error(tf, res):
    """max |num/den - G| / max |G| on 200 frequencies spanning the poles (/10 .. x10)."""
    lam = np.abs(tf.poles())
    lam = lam[lam > 0]
    f = np.geomspace(lam.min() / 10, lam.max() * 10, 200) / (2 * np.pi)
    ref = tf(2j * np.pi * f)
    val = np.polyval(res.num, 2j * np.pi * f) / np.polyval(res.den, 2j * np.pi * f)
    return float(np.max(np.abs(val - ref)) / np.max(np.abs(ref)))


def exact_polynomials(tf):
    """(num, den) of ``tf`` as ascending Fraction lists, by exact interpolation of det(Z(s))
    and det(Z(s)) c Z(s)^-1 b at integer s, Z = M s^2 + C s + K, truncated to the structural
    zeros (relative degree, zero multiplicity at s = 0)."""
    n = tf.n
    Mf = [[to_fraction(x) for x in row] for row in tf.M]
    Cf = [[to_fraction(x) for x in row] for row in tf.C]
    Kf = [[to_fraction(x) for x in row] for row in tf.K]
    bf = [to_fraction(x) for x in tf.b]
    cf = [to_fraction(x) for x in tf.c]
    pts, dets, nums = [], [], []
    s = 0
    while len(pts) < 2 * n + 1:
        s += 1
        Z = [[Mf[r][q] * s * s + Cf[r][q] * s + Kf[r][q] for q in range(n)]
             for r in range(n)]
        det, x = exact_det_solve(Z, bf)
        if det == 0:
            continue
        pts.append(Fraction(s))
        dets.append(det)
        nums.append(det * sum(ci * xi for ci, xi in zip(cf, x, strict=False)))
    den = newton_interpolate(pts, dets)
    numz = newton_interpolate(pts, nums)
    num = poly_add(poly_shift(numz, tf.order) if tf.order else numz,
                   poly_scale(den, to_fraction(tf.feed)) if tf.feed else [Fraction(0)])
    # structural zeros: relative degree and zero multiplicity at s = 0 from the series
    if tf.D == 0:
        rho = tf.relative_degree()
        num = trim(num[:max(len(den) - rho, 1)])
    nu = tf.zero_multiplicity_at_origin() if tf.D == 0 else 0
    for k in range(min(nu, len(num))):
        num[k] = Fraction(0)
    return trim(num), trim(den)


def float_polynomials(tf) -> Rational:
    """num/den of ``tf`` from ss2tf of its state space in p = s / w0 (w0: geometric mean of
    the poles' |lambda|, rad/s), converted back to s, den monic; rel_error not yet set."""
    from scipy.signal import ss2tf  # heavy import, only for this route
    A, B, C, D = tf.state_space()
    lam = np.abs(tf.poles())
    w0 = float(np.exp(np.mean(np.log(lam[lam > 0]))))
    num_p, den_p = ss2tf(A / w0, B / w0, C, D)
    num_p, den_p = np.atleast_1d(num_p[0]), np.atleast_1d(den_p)
    # back to s: coefficient of p^k -> s^k w0^-k  (arrays highest power first)
    deg_n, deg_d = len(num_p) - 1, len(den_p) - 1
    num = num_p * w0 ** -np.arange(deg_n, -1, -1.0)
    den = den_p * w0 ** -np.arange(deg_d, -1, -1.0)
    num, den = num / den[0], den / den[0]
    if tf.D == 0:
        rho = tf.relative_degree()
        num = num[max(len(num) - (deg_d + 1 - rho), 0):]
    return Rational(num, den, False, 0.0)
