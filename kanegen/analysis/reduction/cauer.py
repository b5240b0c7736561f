"""The seed's continued-fraction algebra (Eq. 1-11) on exact coefficients: the Cauer
expansion about s = 0 and about s = infinity, by the Routh array on num/den
(:func:`cauer_routh`) or by the same recursions on series (:func:`cauer_series`); the
remainder's value from G's (:func:`remainder_from_value`), the frequency-matching fit of the
truncated remainder (:func:`fit_remainder`, Eq. 9-11) and the back-substitution to R = N/D
(:func:`back_substitute`).

No model here: coefficient lists are ascending (:mod:`.polynomials`) in whatever variable the
caller uses (the continued-fraction reduction works in p = s / scale, dimensionless).
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from .errors import ReductionError
from .polynomials import (
    LaurentSeries,
    poly_add,
    poly_scale,
    poly_shift,
    series_reciprocal,
    to_fraction,
    trim,
)


def _routh_row(r1, r2, q):
    """The next row of the Routh array: r1[k+1] - q r2[k+1] (r2 shorter by one or equal)."""
    return [r1[k + 1] - q * (r2[k + 1] if k + 1 < len(r2) else 0) for k in range(len(r1) - 1)]


def cauer_routh(num, den, i, j):
    """The seed's Routh-array expansion (Eq. 3-8) of G = num/den (ascending exact lists,
    deg num < deg den).

    Row 1 = den, row 2 = num (ascending powers, Eq. 1); about s = 0:
    ``h_p = A_{p,1} / A_{p+1,1}``, ``A_{p+2,k} = A_{p,k+1} - h_p A_{p+1,k+1}`` (p = 1..i),
    giving G = [h1 + [h2/s + [... + [h_i/s + H_N/H_D]^-1]^-1]^-1]^-1 with H_D = row i+1,
    H_N = row i+2 (Eq. 3-5). Then the two remainder rows are reversed (descending powers) and
    the same recursion gives E_1 (times s), E_2, ..., E_j (Eq. 6) and F_N = row i+j+2,
    F_D = row i+j+1 (Eq. 7-8).

    Returns (h list, E list, F_N, F_D) with F_N, F_D ascending. Raises ReductionError on a
    zero pivot (the expansion does not exist with that many terms)."""
    r1 = trim(den)
    if len(trim(num)) >= len(r1):
        raise ReductionError("G must be strictly proper (deg num < deg den) for Eq. 1")
    # row 2 padded to the nominal length n (Eq. 1: A_21 .. A_2n); rows keep their nominal
    # lengths (row p+2 has one entry less than row p), so a vanishing top entry stays visible
    r2 = list(num) + [Fraction(0)] * (len(r1) - 1 - len(num))
    h, E = [], []
    for p in range(i):
        if all(x == 0 for x in r2):
            raise ReductionError(f"G is exhausted after {p} terms about s = 0 (i = {i} > "
                                 "available); lower i")
        if r2[0] == 0:
            raise ReductionError(f"continued fraction about s = 0 breaks down at h_{p + 1} "
                                 "(zero pivot: the remainder vanishes at s = 0); lower i")
        hp = r1[0] / r2[0]
        h.append(hp)
        r1, r2 = r2, _routh_row(r1, r2, hp)
    # expansion about infinity: the same recursion on the reversed sequences (Step 2)
    d1, d2 = list(reversed(r1)), list(reversed(r2))
    if len(d2) != len(d1) - 1:
        raise ReductionError("the remainder is not strictly proper; cannot expand about "
                             "infinity")
    for p in range(j):
        if all(x == 0 for x in d2):
            raise ReductionError(f"G is exhausted after {p} terms about s = infinity "
                                 f"(j = {j} > available); lower j")
        if d2[0] == 0:
            raise ReductionError(
                f"continued fraction about s = infinity breaks down at E_{p + 1} (zero "
                "pivot: the remainder has relative degree > 1); lower j or raise i")
        ep = d1[0] / d2[0]
        E.append(ep)
        d1, d2 = d2, _routh_row(d1, d2, ep)
    FD = trim(list(reversed(d1)))
    FN = trim(list(reversed(d2))) if d2 else [Fraction(0)]
    return h, E, FN, FD


def cauer_series(taylor, laurent, i, j):
    """The same continued-fraction coefficients as :func:`cauer_routh`, computed from series
    instead of polynomials: ``taylor`` = G's Taylor coefficients about 0 (>= i terms),
    ``laurent`` = G's coefficients of z^k = s^-k about infinity. Each Routh step is one
    reciprocal and one subtraction of a power series (the Routh array *is* this series
    arithmetic on the coefficient rows). Returns (h, E); the remainder's value at a point
    follows from G's by :func:`remainder_from_value` (for Eq. 11). Raises
    :class:`~.polynomials.NotEnoughTerms` when ``laurent`` is too short."""
    h, E = [], []
    S = [Fraction(x) for x in taylor]
    Lz = LaurentSeries(0, [Fraction(x) for x in laurent])    # in z = 1/s
    for p in range(i):
        if not S or S[0] == 0:
            raise ReductionError(f"continued fraction about s = 0 breaks down at h_{p + 1} "
                                 "(zero pivot); lower i")
        inv = series_reciprocal(S, len(S))
        hp = inv[0]
        # h_odd is a constant, h_even multiplies 1/s (S being the previous remainder / s);
        # either way the next step works on (1/S - h)/s, and in z the remainder becomes
        # 1/R_prev - h (h_odd) or 1/R_prev - h z (h_even)
        Lz = Lz.inv().add_monomial(-hp, 0 if p % 2 == 0 else 1)
        h.append(hp)
        S = inv[1:]
    for p in range(j):
        inv = Lz.inv()
        if p % 2 == 0:             # E_odd s: 1/H = E z^-1 + O(1)
            if inv.val != -1:
                raise ReductionError(
                    f"continued fraction about s = infinity breaks down at E_{p + 1} "
                    f"(the remainder has relative degree {-inv.val}, not 1); lower j or "
                    "raise i")
            ep = inv.coeff(-1)
            Lz = inv.add_monomial(-ep, -1)
        else:                      # E_even constant
            if inv.val != 0:
                raise ReductionError(
                    f"continued fraction about s = infinity breaks down at E_{p + 1} "
                    "(zero pivot); lower j")
            ep = inv.coeff(0)
            Lz = inv.add_monomial(-ep, 0)
        E.append(ep)
    return h, E


def remainder_from_value(G, s, h, E):
    """F(s) from G(s) by the continued-fraction map (Eq. 3 and 6 solved for the remainder)."""
    v = complex(G)
    for p, hp in enumerate(h):
        v = 1 / v - (float(hp) if p % 2 == 0 else float(hp) / s)
    for p, ep in enumerate(E):
        v = 1 / v - (float(ep) * s if p % 2 == 0 else float(ep))
    return v


def back_substitute(h, E, TN, TD):
    """R = [h1 + [h2/s + ... [E1 s + [E2 + ... + TN/TD]^-1 ...]^-1]^-1 as (N, D) ascending."""
    N, D = list(TN), list(TD)
    for p in range(len(E) - 1, -1, -1):
        e = to_fraction(E[p])
        if p % 2 == 0:   # 1/(E s + N/D) = D / (E s D + N)
            N, D = D, poly_add(poly_shift(poly_scale(D, e)), N)
        else:            # 1/(E + N/D) = D / (E D + N)
            N, D = D, poly_add(poly_scale(D, e), N)
    for p in range(len(h) - 1, -1, -1):
        hp = to_fraction(h[p])
        if p % 2 == 0:   # 1/(h + N/D) = D / (h D + N)
            N, D = D, poly_add(poly_scale(D, hp), N)
        else:            # 1/(h/s + N/D) = s D / (h D + s N)
            N, D = poly_shift(D), poly_add(poly_scale(D, hp), poly_shift(N))
    return trim(N), trim(D)


def fit_remainder(pk, Fk, m):
    """T_N/T_D = (p^(m-1) + y_{m-2} p^(m-2) + .. + y0) / (x_m p^m + .. + x0) with
    T(p_k) = F_k (Eq. 9-11): 2m real linear equations T_N(p_k) - F_k T_D(p_k) = 0."""
    if m == 0:
        return [Fraction(0)], [Fraction(1)]
    rows, rhs = [], []
    for p, F in zip(pk, Fk, strict=False):
        # unknowns: y_0..y_{m-2}, x_0..x_m
        row = [p ** l for l in range(m - 1)] + [-F * p ** l for l in range(m + 1)]
        rows.append(row)
        rhs.append(-p ** (m - 1))
    Ac = np.array(rows, dtype=complex)
    bc = np.array(rhs, dtype=complex)
    A = np.vstack([Ac.real, Ac.imag])
    b = np.concatenate([bc.real, bc.imag])
    cond = np.linalg.cond(A)
    if not np.isfinite(cond) or cond > 1e13:
        raise ReductionError(f"the frequency-matching equations (Eq. 11) are singular "
                             f"(condition {cond:.1e}): choose other or fewer frequencies")
    sol = np.linalg.solve(A, b)
    y = [Fraction(float(v)) for v in sol[:m - 1]] + [Fraction(1)]
    x = [Fraction(float(v)) for v in sol[m - 1:]]
    return trim(y), trim(x)
