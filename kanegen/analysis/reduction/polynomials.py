"""Exact (Fraction) arithmetic on polynomials and power series, the form the continued
fraction works in.

A polynomial or a power series is an *ascending* coefficient list (index k: the coefficient of
s^k), as in the seed's Routh array; :func:`poly_descending` converts to numpy's highest-power-
first floats. Also: exact determinant and solve, exact interpolation (for the exact num/den of
the full model). Dimensionless: the callers choose the variable (s in rad/s, or p = s/scale).
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np


def to_fraction(x) -> Fraction:
    """x as a Fraction (a float converted exactly; a Fraction unchanged)."""
    return x if isinstance(x, Fraction) else Fraction(float(x))


def trim(p):
    """Drop trailing (highest-power) exact zeros of an ascending coefficient list."""
    p = list(p)
    while len(p) > 1 and p[-1] == 0:
        p.pop()
    return p


def poly_add(a, b):
    """a + b."""
    n = max(len(a), len(b))
    return trim([(a[k] if k < len(a) else 0) + (b[k] if k < len(b) else 0) for k in range(n)])


def poly_scale(a, c):
    """c a."""
    return trim([c * x for x in a])


def poly_shift(a, k=1):
    """Multiply by s^k."""
    return trim([Fraction(0)] * k + list(a)) if any(a) else [Fraction(0)]


def poly_eval(a, s):
    """Evaluate an ascending coefficient list at s (Horner)."""
    v = 0
    for x in reversed(a):
        v = v * s + complex(x) if isinstance(s, complex) else v * s + x
    return v


def poly_descending(a) -> np.ndarray:
    """Ascending Fraction list -> numpy highest-power-first float array."""
    return np.array([float(x) for x in reversed(trim(a))])


def series_reciprocal(a, count):
    """Reciprocal of a power series a (a[0] != 0), ``count`` terms."""
    out = [Fraction(0)] * count
    out[0] = 1 / a[0]
    for k in range(1, count):
        acc = Fraction(0)
        for l in range(1, min(k, len(a) - 1) + 1):
            acc += a[l] * out[k - l]
        out[k] = -acc / a[0]
    return out


def series_quotient(num, den, count):
    """Power series of num/den (ascending lists, den[0] != 0), count terms."""
    if count <= 0:
        return []
    inv = series_reciprocal(den, count)
    return [sum((num[l] * inv[k - l] for l in range(min(k, len(num) - 1) + 1)), Fraction(0))
            for k in range(count)]


class NotEnoughTerms(Exception):
    """A truncated series was asked for a coefficient beyond the terms it knows."""


class LaurentSeries:
    """A truncated Laurent series sum_k c_k x^(val + k), known up to O(x^(val + len(c)))."""

    def __init__(self, val, coef):
        coef = list(coef)
        while coef and coef[0] == 0:
            coef.pop(0)
            val += 1
        self.val, self.c = val, coef

    @property
    def order(self):          # known up to O(x^order)
        return self.val + len(self.c)

    def coeff(self, k):
        if k >= self.order:
            raise NotEnoughTerms(k)
        i = k - self.val
        return self.c[i] if i >= 0 else Fraction(0)

    def inv(self):
        if not self.c:
            raise NotEnoughTerms(self.val)
        return LaurentSeries(-self.val, series_reciprocal(self.c, len(self.c)))

    def add_monomial(self, a, k):
        """self + a x^k."""
        if k >= self.order:
            raise NotEnoughTerms(k)
        if k < self.val:
            c = [Fraction(a)] + [Fraction(0)] * (self.val - k - 1) + self.c
            return LaurentSeries(k, c)
        c = list(self.c)
        c[k - self.val] += a
        return LaurentSeries(self.val, c)


def exact_det_solve(Z, b):
    """det(Z) and Z^-1 b by Gaussian elimination in Fractions (exact); (0, None) when Z is
    singular."""
    n = len(Z)
    A = [list(row) + [b[r]] for r, row in enumerate(Z)]
    det = Fraction(1)
    for k in range(n):
        piv = next((r for r in range(k, n) if A[r][k] != 0), None)
        if piv is None:
            return Fraction(0), None
        if piv != k:
            A[k], A[piv] = A[piv], A[k]
            det = -det
        det *= A[k][k]
        inv = 1 / A[k][k]
        for r in range(k + 1, n):
            f = A[r][k] * inv
            if f:
                Ar, Ak = A[r], A[k]
                for q in range(k, n + 1):
                    Ar[q] -= f * Ak[q]
    x = [Fraction(0)] * n
    for k in range(n - 1, -1, -1):
        acc = A[k][n] - sum(A[k][q] * x[q] for q in range(k + 1, n))
        x[k] = acc / A[k][k]
    return det, x


def newton_interpolate(xs, ys):
    """Exact interpolating polynomial (ascending coefficients) through (xs, ys)."""
    n = len(xs)
    coef = list(ys)
    for j in range(1, n):
        for i in range(n - 1, j - 1, -1):
            coef[i] = (coef[i] - coef[i - 1]) / (xs[i] - xs[i - j])
    poly = [coef[-1]]
    for k in range(n - 2, -1, -1):
        # poly = poly * (s - xs[k]) + coef[k]
        new = [Fraction(0)] * (len(poly) + 1)
        for q, a in enumerate(poly):
            new[q + 1] += a
            new[q] -= a * xs[k]
        new[0] += coef[k]
        poly = new
    return trim(poly)
