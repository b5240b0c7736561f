"""Model reduction of one input/output channel (issue 6): continued fractions with frequency
matching (seed 000, second note), against balanced and modal truncation.

The full model is the small-oscillation model ``M x'' + C x' + K x = b w``, ``y = c x^(order)``
(+ a ground-acceleration feedthrough), i.e. the transfer function

    G(s) = s^order c (M s^2 + C s + K)^-1 b + feed,

built from a compiled model by :func:`transfer_function` with the same input/output resolution
as :func:`kanegen.analysis.frf` (so ``G(j 2 pi f)`` is exactly the FRF). It is available as

* a pointwise evaluation (one complex solve of the second-order matrices per frequency),
* a state space (A, B, C, D) in mass-normalised coordinates, balanced by
  :func:`scipy.linalg.matrix_balance` (no explicit M^-1, no polynomial coefficients),
* its time moments (Taylor coefficients about s = 0) and Markov parameters (coefficients of
  s^-k about s = infinity), from recurrences on the second-order matrices,
* a rational function num/den (:meth:`TransferFunction.rational`) where the order allows:
  **exact** (Fraction arithmetic on the float matrices: det and adjugate evaluated at 2n+1
  integer points and interpolated exactly) up to ``max_exact_dof`` = 12 degrees of freedom;
  from ``scipy.signal.ss2tf`` of the frequency-scaled balanced state space up to 40 states,
  with the achieved accuracy measured against the pointwise evaluation and the conversion
  **refused** when it is worse than 1e-6 (relative, on a frequency grid) or above 40 states.
  Polynomial coefficients of a degree-2n characteristic polynomial lose accuracy roughly as
  the spread of the poles to the power n: the 78-DOF seated human (poles from 6 to 84 000
  rad/s, degree 156) cannot be written as num/den in floating point at all.

Structural zeros. Rigid-body invariance makes some coefficients vanish exactly in exact
arithmetic (e.g. for a seat-acceleration input and an absolute acceleration output the direct
term c M^-1 b + 1 and the first Markov parameters are zero: the transmissibility is strictly
proper of relative degree = the number of springs on the path). In floating point they come
out at rounding level. Every matrix-vector product of the series recurrences therefore sets an
entry to zero when it is below ``ZERO_TOL`` (1e-10) times the sum of the magnitudes of its
terms (its rounding-error scale), and the exact polynomials are truncated to the relative
degree and the zero multiplicity at s = 0 so found.

Reduction methods (all return a :class:`ReducedModel` with the same interface):

``cf``  :func:`reduce_cf` -- the seed's method: Cauer continued fraction about s = 0 for i terms
        (Eq. 3-5), about s = infinity for j terms on the reversed remainder (Eq. 6-8), the
        remainder replaced by T_N/T_D of order m with y_{m-1} = 1 (Eq. 9-10) fitted so that it
        equals the true remainder at s = j w_1..j w_m (Eq. 11), then back-substituted to
        R(s) of order r = (i + j)/2 + m. See its docstring for the reading of the order
        relation and for the two equivalent routes (Routh array on num/den, or the same
        recurrences on the moment/Markov series, which needs no polynomial of G: the 78-DOF
        model is reduced directly, without a pre-reduced intermediate model).
        :func:`reduce_cf_search` chooses i, j and the points (phase crossover kept, peaks,
        band points) as the stable R with the smallest band error - the CF itself does not
        guarantee a stable R, and with the seed's two points it often is not.
``bt``  :func:`balanced_truncation` -- square-root balanced truncation (Lyapunov gramians by
        :func:`scipy.linalg.solve_continuous_lyapunov`, square-root factors, SVD); Hankel
        singular values and the bound ||G - R||_inf <= 2 sum(discarded sigma).
``modal`` :func:`modal_truncation` -- keep the r states of the most dominant (or lowest) modes.

Balanced and modal truncation need an asymptotically stable full model (every pole with
Re < 0), the continued fraction a G finite at s = 0 (K nonsingular, for the time moments): a
model with rigid-body modes (singular K) is refused by all three, an undamped one by bt and
modal, with a one-line ReductionError. python-control is not used.

:func:`robustness` implements the point of the seed (reduction under parameter variation) and
:func:`frequency_error` the error measures. Frequencies in Hz unless a name says rad/s.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import scipy.linalg as sla

from ..errors import InputError
from ..runtime import single_blas_thread

ZERO_TOL = 1e-10        # relative rounding level below which a computed coefficient is zero
MAX_EXACT_DOF = 12      # exact rational num/den up to this many degrees of freedom
MAX_FLOAT_STATES = 40   # ss2tf route up to this many states (accuracy is then measured)
RATIONAL_RTOL = 1e-6    # refuse a float num/den less accurate than this on a frequency grid


class ReductionError(InputError):
    """A reduction cannot be carried out as asked (breakdown, unsupported system, bad
    options); one line naming what to change."""


# ----------------------------------------------------------------------------------------
# small exact helpers
# ----------------------------------------------------------------------------------------
def _F(x) -> Fraction:
    return x if isinstance(x, Fraction) else Fraction(float(x))


def _trim(p):
    """Drop trailing (highest-power) exact zeros of an ascending coefficient list."""
    p = list(p)
    while len(p) > 1 and p[-1] == 0:
        p.pop()
    return p


def _padd(a, b):
    n = max(len(a), len(b))
    return _trim([(a[k] if k < len(a) else 0) + (b[k] if k < len(b) else 0) for k in range(n)])


def _pscale(a, c):
    return _trim([c * x for x in a])


def _pshift(a, k=1):
    """Multiply by s^k."""
    return _trim([Fraction(0)] * k + list(a)) if any(a) else [Fraction(0)]


def _peval(a, s):
    """Evaluate an ascending coefficient list at s (Horner)."""
    v = 0
    for x in reversed(a):
        v = v * s + complex(x) if isinstance(s, complex) else v * s + x
    return v


def _poly_desc(a) -> np.ndarray:
    """Ascending Fraction list -> numpy highest-power-first float array."""
    return np.array([float(x) for x in reversed(_trim(a))])


def _series_inv(a, count):
    """Reciprocal of a power series a (a[0] != 0), ``count`` terms."""
    out = [Fraction(0)] * count
    out[0] = 1 / a[0]
    for k in range(1, count):
        acc = Fraction(0)
        for l in range(1, min(k, len(a) - 1) + 1):
            acc += a[l] * out[k - l]
        out[k] = -acc / a[0]
    return out


class _Laurent:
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
            raise _NotEnoughTerms(k)
        i = k - self.val
        return self.c[i] if i >= 0 else Fraction(0)

    def inv(self):
        if not self.c:
            raise _NotEnoughTerms(self.val)
        return _Laurent(-self.val, _series_inv(self.c, len(self.c)))

    def add_monomial(self, a, k):
        """self + a x^k."""
        if k >= self.order:
            raise _NotEnoughTerms(k)
        if k < self.val:
            c = [Fraction(a)] + [Fraction(0)] * (self.val - k - 1) + self.c
            return _Laurent(k, c)
        c = list(self.c)
        c[k - self.val] += a
        return _Laurent(self.val, c)


class _NotEnoughTerms(Exception):
    pass


# ----------------------------------------------------------------------------------------
# the full model's transfer function
# ----------------------------------------------------------------------------------------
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


@dataclass
class TransferFunction:
    """SISO G(s) = s^order c (M s^2 + C s + K)^-1 b + feed of a linear model (see module
    docstring). Build with :func:`transfer_function` or :meth:`from_matrices`."""
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    b: np.ndarray
    c: np.ndarray
    order: int = 0
    feed: float = 0.0
    name: str = ""
    input: str = ""
    output: str = ""
    input_unit: str = ""
    output_unit: str = ""
    _cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_matrices(cls, M, C, K, b, c, order=0, feed=0.0, **kw):
        f = lambda x: np.array(x, dtype=float)  # noqa: E731
        return cls(f(M), f(C), f(K), f(b).ravel(), f(c).ravel(), int(order), float(feed), **kw)

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @property
    def n_states(self) -> int:
        return 2 * self.n

    # -- evaluation ---------------------------------------------------------------------
    def __call__(self, s):
        s_arr = np.atleast_1d(np.asarray(s, dtype=complex))
        out = np.empty(s_arr.shape, dtype=complex)
        for k, sk in enumerate(s_arr.flat):
            x = sla.solve(self.M * sk * sk + self.C * sk + self.K, self.b.astype(complex),
                          check_finite=False)
            out.flat[k] = sk ** self.order * (self.c @ x) + self.feed
        return out if np.ndim(s) else out[0]

    def frequency_response(self, freqs_hz):
        return self(2j * np.pi * np.asarray(freqs_hz, dtype=float))

    # -- state space ----------------------------------------------------------------------
    @property
    def D(self) -> float:
        """G(infinity): c M^-1 b + feed for acceleration outputs (zeroed at rounding level),
        else 0."""
        if "D" not in self._cache:
            d = 0.0
            if self.order == 2:
                y = sla.cho_solve(self._chol(), self.b)
                d = float(self.c @ y) + self.feed
                scale = float(np.abs(self.c) @ np.abs(y)) + abs(self.feed)
                if abs(d) <= ZERO_TOL * scale:
                    d = 0.0
            elif self.order < 2:
                d = self.feed
            else:
                raise ReductionError(f"output derivative order {self.order} > 2 gives an "
                                     "improper transfer function")
            self._cache["D"] = d
        return self._cache["D"]

    def _chol(self):
        if "chol" not in self._cache:
            Ms = 0.5 * (self.M + self.M.T)
            try:
                self._cache["chol"] = sla.cho_factor(Ms, lower=True)
            except np.linalg.LinAlgError:
                raise ReductionError("the mass matrix is not positive definite") from None
        return self._cache["chol"]

    def state_space(self):
        """(A, B, C, D) with x = (L^T q, L^T u), M = L L^T (mass-normalised, so the stiffness
        and damping blocks are L^-1 K L^-T and L^-1 C L^-T), then balanced by a diagonal
        similarity (:func:`scipy.linalg.matrix_balance`). D is :attr:`D`."""
        if "ss" in self._cache:
            return self._cache["ss"]
        L = np.tril(self._chol()[0])
        n = self.n
        Li = lambda X: sla.solve_triangular(L, X, lower=True)  # noqa: E731
        Kt = Li(Li(self.K).T).T        # L^-1 K L^-T
        Ct = Li(Li(self.C).T).T
        bt = Li(self.b)
        ct = Li(self.c)                # c q = c L^-T xi = (L^-1 c) . xi
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Kt, -Ct]])
        B = np.concatenate([np.zeros(n), bt])[:, None]
        if self.order == 0:
            Cr = np.concatenate([ct, np.zeros(n)])
        elif self.order == 1:
            Cr = np.concatenate([np.zeros(n), ct])
        elif self.order == 2:
            Cr = np.concatenate([-ct @ Kt, -ct @ Ct])
        else:
            raise ReductionError(f"output derivative order {self.order} > 2 is improper")
        Cr = Cr[None, :]
        _, (sc, _) = sla.matrix_balance(A, permute=False, separate=True)
        A = A * (1 / sc)[:, None] * sc[None, :]
        B = B / sc[:, None]
        Cr = Cr * sc[None, :]
        self._cache["ss"] = (A, B, Cr, np.array([[self.D]]))
        return self._cache["ss"]

    @single_blas_thread()
    def poles(self) -> np.ndarray:
        if "poles" not in self._cache:
            A = self.state_space()[0]
            self._cache["poles"] = np.linalg.eigvals(A)
        return self._cache["poles"]

    def check_stable(self, what="this method"):
        """Raise ReductionError unless every pole has Re < 0 (relative margin 1e-9)."""
        lam = self.poles()
        scale = max(np.abs(lam).max(), 1.0)
        if np.any(lam.real >= -1e-9 * np.maximum(np.abs(lam), 1e-12 * scale)):
            worst = lam[np.argmax(lam.real)]
            raise ReductionError(
                f"{what} needs an asymptotically stable model; pole {worst:.4g} has Re >= 0 "
                "(rigid-body or undamped modes): unsupported - add support springs/damping or "
                "reduce only the stable part")

    # -- series about 0 and infinity ----------------------------------------------------
    def _series(self, kind, count, scale):
        """Coefficients of G(scale p) in p^k (kind 'taylor') or in z^k, z = 1/p ('markov'),
        k = 0..count-1, as Fractions of the float results (rounding-level zeros exact)."""
        key = (kind, count, float(scale))
        if key in self._cache:
            return self._cache[key]
        w0 = float(scale)
        n = self.n
        b = self.b
        tol = ZERO_TOL

        def mv(pairs):
            """sum of Mat @ x with entries below their rounding scale set to zero."""
            y = np.zeros(n)
            bound = np.zeros(n)
            for Mat, x in pairs:
                y += Mat @ x
                bound += np.abs(Mat) @ np.abs(x)
            y[np.abs(y) <= tol * bound] = 0.0
            return y

        def dot(x, extra=0.0):
            v = float(self.c @ x) + extra
            bound = float(np.abs(self.c) @ np.abs(x)) + abs(extra)
            return 0.0 if abs(v) <= tol * bound else v

        if kind == "taylor":
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    lu = sla.lu_factor(self.K)
            except Exception:
                lu = None
            if lu is None or not np.all(np.isfinite(lu[0])) or \
                    np.min(np.abs(np.diag(lu[0]))) <= 1e-13 * np.abs(self.K).max():
                raise ReductionError("K is singular (rigid-body modes): G has a pole at s = 0 "
                                     "and no Taylor series there; unsupported")
            Cs, Ms = self.C * w0, self.M * w0 * w0
            need = count - self.order
            X = []
            for k in range(max(need, 0)):
                if k == 0:
                    rhs = b.copy()
                elif k == 1:
                    rhs = -mv([(Cs, X[0])])
                else:
                    rhs = -mv([(Cs, X[k - 1]), (Ms, X[k - 2])])
                X.append(sla.lu_solve(lu, rhs) if np.any(rhs) else np.zeros(n))
            g = [0.0] * count
            for k in range(count):
                if k == 0 and self.order == 0:
                    g[0] = dot(X[0], self.feed)
                elif k == 0:
                    g[0] = self.feed
                elif k >= self.order:
                    g[k] = w0 ** self.order * dot(X[k - self.order])
        else:
            chol = self._chol()
            Cs, Ks = self.C / w0, self.K / (w0 * w0)
            # X(s) = sum_k Y_k s^-(k+2); in p: Y''_k z^(k+2)
            Y = []
            for k in range(count + 2):
                if k == 0:
                    y = sla.cho_solve(chol, b) / (w0 * w0)
                elif k == 1:
                    r = -mv([(Cs, Y[0])])
                    y = sla.cho_solve(chol, r) if np.any(r) else np.zeros(n)
                else:
                    r = -mv([(Cs, Y[k - 1]), (Ks, Y[k - 2])])
                    y = sla.cho_solve(chol, r) if np.any(r) else np.zeros(n)
                Y.append(y)
            g = [0.0] * count
            for lz in range(count):        # coefficient of z^lz: k = lz + order - 2
                k = lz + self.order - 2
                extra = self.feed if lz == 0 else 0.0
                if k >= 0:
                    g[lz] = dot(w0 ** self.order * Y[k], extra)
                elif lz == 0:
                    g[lz] = extra
        out = [Fraction(float(v)) for v in g]
        self._cache[key] = out
        return out

    def taylor(self, count, scale=1.0):
        """Time moments: G(s) = sum_k t_k (s/scale)^k about s = 0 (floats)."""
        return np.array([float(v) for v in self._series("taylor", count, scale)])

    def markov(self, count, scale=1.0):
        """G(s) = sum_k g_k (scale/s)^k about s = infinity (floats; g_0 = D, g_1, g_2.. the
        Markov parameters C A^(k-1) B times scale^-k)."""
        return np.array([float(v) for v in self._series("markov", count, scale)])

    def _first_nonzero(self, kind):
        lam = np.abs(self.poles())
        lam = lam[lam > 0]
        # scale by the largest (infinity) or smallest (zero) pole: terms stay O(1)
        w = float(lam.max() if kind == "markov" else lam.min()) if len(lam) else 1.0
        limit = 2 * self.n + 3
        count = min(8, limit)
        while True:
            g = self._series(kind, count, w)
            for k, v in enumerate(g):
                if v != 0:
                    return k
            if count >= limit:
                return None
            count = min(2 * count, limit)

    def relative_degree(self) -> int:
        """Index of the first nonzero coefficient of the series about infinity (0 when G has
        a direct term)."""
        k = self._first_nonzero("markov")
        if k is None:
            raise ReductionError("G is zero at every order about infinity (b or c is zero?)")
        return k

    def zero_multiplicity_at_origin(self) -> int:
        """Multiplicity of the zero of G at s = 0 (index of the first nonzero time moment)."""
        k = self._first_nonzero("taylor")
        if k is None:
            raise ReductionError("G vanishes identically about s = 0 (b or c is zero?)")
        return k

    # -- rational form ------------------------------------------------------------------
    @single_blas_thread()
    def rational(self, exact=None, max_exact_dof=MAX_EXACT_DOF, max_states=MAX_FLOAT_STATES):
        """num/den of G (see module docstring for when this is exact, float or refused)."""
        key = ("rational", exact, max_exact_dof, max_states)
        if key in self._cache:
            return self._cache[key]
        if exact is None:
            exact = self.n <= max_exact_dof
        if exact:
            if self.n > max_exact_dof:
                raise ReductionError(f"exact num/den limited to {max_exact_dof} DOF "
                                     f"(model has {self.n})")
            num, den = self._exact_polys()
            res = Rational(_poly_desc(num), _poly_desc(den), True, 0.0, num, den)
        else:
            if self.n_states > max_states:
                raise ReductionError(
                    f"num/den of a {self.n_states}-state transfer function would lose all "
                    f"accuracy in floating point (limit {max_states} states); use the "
                    "state space or the series route (reduce_cf(route='series'))")
            res = self._float_polys()
        f = self._check_grid()
        ref = self(2j * np.pi * f)
        val = np.polyval(res.num, 2j * np.pi * f) / np.polyval(res.den, 2j * np.pi * f)
        res.rel_error = float(np.max(np.abs(val - ref)) / np.max(np.abs(ref)))
        if not res.exact and res.rel_error > RATIONAL_RTOL:
            raise ReductionError(
                f"num/den from ss2tf is inaccurate (relative error {res.rel_error:.1e} > "
                f"{RATIONAL_RTOL:g} on a frequency grid); the polynomial coefficients cannot "
                "represent this model - use the series route")
        self._cache[key] = res
        return res

    def _check_grid(self):
        lam = np.abs(self.poles())
        lam = lam[lam > 0]
        return np.geomspace(lam.min() / 10, lam.max() * 10, 200) / (2 * np.pi)

    def _exact_polys(self):
        n = self.n
        Mf = [[_F(x) for x in row] for row in self.M]
        Cf = [[_F(x) for x in row] for row in self.C]
        Kf = [[_F(x) for x in row] for row in self.K]
        bf = [_F(x) for x in self.b]
        cf = [_F(x) for x in self.c]
        pts, dets, nums = [], [], []
        s = 0
        while len(pts) < 2 * n + 1:
            s += 1
            Z = [[Mf[r][q] * s * s + Cf[r][q] * s + Kf[r][q] for q in range(n)]
                 for r in range(n)]
            det, x = _exact_det_solve(Z, bf)
            if det == 0:
                continue
            pts.append(Fraction(s))
            dets.append(det)
            nums.append(det * sum(ci * xi for ci, xi in zip(cf, x, strict=False)))
        den = _newton_interp(pts, dets)
        numz = _newton_interp(pts, nums)
        num = _padd(_pshift(numz, self.order) if self.order else numz,
                    _pscale(den, _F(self.feed)) if self.feed else [Fraction(0)])
        # structural zeros: relative degree and zero multiplicity at s = 0 from the series
        if self.D == 0:
            rho = self.relative_degree()
            num = _trim(num[:max(len(den) - rho, 1)])
        nu = self.zero_multiplicity_at_origin() if self.D == 0 else 0
        for k in range(min(nu, len(num))):
            num[k] = Fraction(0)
        return _trim(num), _trim(den)

    def _float_polys(self):
        from scipy.signal import ss2tf
        A, B, C, D = self.state_space()
        lam = np.abs(self.poles())
        w0 = float(np.exp(np.mean(np.log(lam[lam > 0]))))
        num_p, den_p = ss2tf(A / w0, B / w0, C, D)
        num_p, den_p = np.atleast_1d(num_p[0]), np.atleast_1d(den_p)
        # back to s: coefficient of p^k -> s^k w0^-k  (arrays highest power first)
        deg_n, deg_d = len(num_p) - 1, len(den_p) - 1
        num = num_p * w0 ** -np.arange(deg_n, -1, -1.0)
        den = den_p * w0 ** -np.arange(deg_d, -1, -1.0)
        num, den = num / den[0], den / den[0]
        if self.D == 0:
            rho = self.relative_degree()
            num = num[max(len(num) - (deg_d + 1 - rho), 0):]
        return Rational(num, den, False, 0.0)


def _exact_det_solve(Z, b):
    """det(Z) and Z^-1 b by Gaussian elimination in Fractions (exact)."""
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


def _newton_interp(xs, ys):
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
    return _trim(poly)


@single_blas_thread()
def transfer_function(model, input, output, lin=None, p=None, q0=None) -> TransferFunction:
    """G(s) of a compiled model between an input and an output spec (as for
    :func:`kanegen.analysis.frf`: a model input, ``force:BODY[@X,Y,Z]:AXIS``,
    ``torque:BODY:AXIS``; ``COORD[.velocity|.acceleration]`` or
    ``BODY[@X,Y,Z].displacement|velocity|acceleration.AXIS``)."""
    from .ports import ground_direction, resolve_input, resolve_output
    lin = lin or model.linearize(q0=q0, p=p)
    inp = resolve_input(model, lin, input, p)
    gd = ground_direction(model, lin) if inp.is_ground_input else None
    out = resolve_output(model, lin, output, p, gd)
    return TransferFunction.from_matrices(
        lin.M, lin.C, lin.K, inp.vector, out.vector, out.order, out.ground_feedthrough,
        name=model.name, input=input, output=output, input_unit=inp.unit,
        output_unit=out.unit)


# ----------------------------------------------------------------------------------------
# reduced models
# ----------------------------------------------------------------------------------------
@dataclass
class ReducedModel:
    """A reduced SISO model R(s). ``num``/``den``: highest power first, in s;
    (A, B, C, D): a real state space of order ``order``; ``info``: method-specific data
    (continued-fraction coefficients, Hankel singular values, kept modes, timings)."""
    method: str
    order: int
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    info: dict = field(default_factory=dict)
    num_p: np.ndarray = None      # CF: exact representation in p = s / scale
    den_p: np.ndarray = None
    scale: float = 1.0

    def __call__(self, s):
        s_arr = np.atleast_1d(np.asarray(s, dtype=complex))
        if self.num_p is not None:
            p = s_arr / self.scale
            out = np.polyval(self.num_p, p) / np.polyval(self.den_p, p)
        else:
            out = np.empty(s_arr.shape, dtype=complex)
            eye = np.eye(self.order)
            for k, sk in enumerate(s_arr.flat):
                out.flat[k] = (self.C @ np.linalg.solve(sk * eye - self.A, self.B))[0, 0] \
                    + self.D[0, 0]
        return out if np.ndim(s) else out[0]

    def frequency_response(self, freqs_hz):
        return self(2j * np.pi * np.asarray(freqs_hz, dtype=float))

    def poles(self):
        return np.linalg.eigvals(self.A) if self.order else np.array([])

    @property
    def stable(self) -> bool:
        return bool(np.all(self.poles().real < 0))

    def tf(self):
        """(num, den) in s, highest power first, den monic."""
        if self.num_p is not None:
            r = len(self.den_p) - 1
            den = self.den_p * self.scale ** -np.arange(r, -1, -1.0)
            dn = len(self.num_p) - 1
            num = self.num_p * self.scale ** -np.arange(dn, -1, -1.0)
            return num / den[0], den / den[0]
        from scipy.signal import ss2tf
        num, den = ss2tf(self.A, self.B, self.C, self.D)
        return np.atleast_1d(num[0]), np.atleast_1d(den)

    def taylor(self, count, scale=1.0):
        """Taylor coefficients about s = 0 in (s/scale)^k (compare TransferFunction.taylor)."""
        num, den = self._p_polys(scale)
        return np.array([float(v) for v in _series_div(num, den, count)])

    def markov(self, count, scale=1.0):
        """Coefficients of (scale/s)^k about s = infinity (compare TransferFunction.markov)."""
        num, den = self._p_polys(scale)
        r = len(den) - 1
        # R = num/den = z^(r - deg num) * rev(num)(z) / rev(den)(z) in z = 1/p
        numr = list(reversed(num)) + [Fraction(0)] * 0
        denr = list(reversed(den))
        shift = r - (len(num) - 1)
        ser = _series_div(numr, denr, max(count - shift, 0))
        out = [Fraction(0)] * shift + ser
        return np.array([float(v) for v in out[:count]])

    def _p_polys(self, scale):
        num, den = self.tf()
        a = [Fraction(float(x)) * Fraction(float(scale)) ** k
             for k, x in enumerate(reversed(num))]
        d = [Fraction(float(x)) * Fraction(float(scale)) ** k
             for k, x in enumerate(reversed(den))]
        return _trim(a), _trim(d)


def _series_div(num, den, count):
    """Power series of num/den (ascending lists, den[0] != 0), count terms."""
    if count <= 0:
        return []
    inv = _series_inv(den, count)
    return [sum((num[l] * inv[k - l] for l in range(min(k, len(num) - 1) + 1)), Fraction(0))
            for k in range(count)]


def _realize(num, den):
    """Controllable canonical (A, B, C, D) of num/den (highest power first, den monic,
    deg num <= deg den)."""
    den = np.asarray(den, float)
    num = np.asarray(num, float)
    r = len(den) - 1
    num = np.concatenate([np.zeros(r + 1 - len(num)), num])
    d = num[0]
    rem = num - d * den
    A = np.zeros((r, r))
    B = np.zeros((r, 1))
    if r:
        A[0, :] = -den[1:]
        A[1:, :-1] = np.eye(r - 1)
        B[0, 0] = 1.0
    C = rem[1:][None, :]
    return A, B, C, np.array([[d]])


# ----------------------------------------------------------------------------------------
# the seed's method: continued fractions + frequency matching
# ----------------------------------------------------------------------------------------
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
    r1 = _trim(den)
    if len(_trim(num)) >= len(r1):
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
        r3 = [r1[k + 1] - hp * (r2[k + 1] if k + 1 < len(r2) else 0)
              for k in range(len(r1) - 1)]
        h.append(hp)
        r1, r2 = r2, r3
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
        d3 = [d1[k + 1] - ep * (d2[k + 1] if k + 1 < len(d2) else 0)
              for k in range(len(d1) - 1)]
        E.append(ep)
        d1, d2 = d2, d3
    FD = _trim(list(reversed(d1)))
    FN = _trim(list(reversed(d2))) if d2 else [Fraction(0)]
    return h, E, FN, FD


def cauer_series(taylor, laurent, i, j):
    """The same continued-fraction coefficients as :func:`cauer_routh`, computed from series
    instead of polynomials: ``taylor`` = G's Taylor coefficients about 0 (>= i terms),
    ``laurent`` = G's coefficients of z^k = s^-k about infinity. Each Routh step is one
    reciprocal and one subtraction of a power series (the Routh array *is* this series
    arithmetic on the coefficient rows). Returns (h, E, step) where ``step(value, s)``
    maps a value G(s) to the remainder F(s) at the same s (for Eq. 11)."""
    h, E = [], []
    S = [Fraction(x) for x in taylor]
    Lz = _Laurent(0, [Fraction(x) for x in laurent])    # in z = 1/s
    for p in range(i):
        if not S or S[0] == 0:
            raise ReductionError(f"continued fraction about s = 0 breaks down at h_{p + 1} "
                                 "(zero pivot); lower i")
        inv = _series_inv(S, len(S))
        if p % 2 == 0:             # h_odd: constant
            hp = inv[0]
            S1 = inv[1:]           # (1/S - h)/s : the next step works on S1 with one s out
            Lz = Lz.inv().add_monomial(-hp, 0)
        else:                      # h_even / s: S here is (previous remainder)/s
            hp = inv[0]
            S1 = inv[1:]           # 1/(s S) - h/s = (1/S - h)/s
            # in z: previous remainder R_prev = (s S) ; H = 1/R_prev - h z
            Lz = Lz.inv().add_monomial(-hp, 1)
        h.append(hp)
        S = S1
    for p in range(j):
        try:
            inv = Lz.inv()
        except _NotEnoughTerms:
            raise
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


def _cf_remainder_value(G, s, h, E):
    """F(s) from G(s) by the continued-fraction map (Eq. 3 and 6 solved for the remainder)."""
    v = complex(G)
    for p, hp in enumerate(h):
        v = 1 / v - (float(hp) if p % 2 == 0 else float(hp) / s)
    for p, ep in enumerate(E):
        v = 1 / v - (float(ep) * s if p % 2 == 0 else float(ep))
    return v


def _back_substitute(h, E, TN, TD):
    """R = [h1 + [h2/s + ... [E1 s + [E2 + ... + TN/TD]^-1 ...]^-1]^-1 as (N, D) ascending."""
    N, D = list(TN), list(TD)
    for p in range(len(E) - 1, -1, -1):
        e = _F(E[p])
        if p % 2 == 0:   # 1/(E s + N/D) = D / (E s D + N)
            N, D = D, _padd(_pshift(_pscale(D, e)), N)
        else:            # 1/(E + N/D) = D / (E D + N)
            N, D = D, _padd(_pscale(D, e), N)
    for p in range(len(h) - 1, -1, -1):
        hp = _F(h[p])
        if p % 2 == 0:   # 1/(h + N/D) = D / (h D + N)
            N, D = D, _padd(_pscale(D, hp), N)
        else:            # 1/(h/s + N/D) = s D / (h D + s N)
            N, D = _pshift(D), _padd(_pscale(D, hp), _pshift(N))
    return _trim(N), _trim(D)


def _fit_remainder(pk, Fk, m):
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
    return _trim(y), _trim(x)


def default_cf_terms(order, m, j_min=0):
    """(i, j) for a given order r and m matched frequencies: i + j = 2(r - m), with j = 2
    (the initial, high-frequency behaviour) when r - m >= 2, at least ``j_min`` (rounded up
    to even; see reduce_cf on G = G(0) + s^nu G'), the rest about s = 0 (low frequencies)."""
    k = order - m
    if k < 0:
        raise ReductionError(f"order {order} is lower than the number of matched "
                             f"frequencies m = {m}")
    j_min = j_min + (j_min % 2)
    j = max(2 if k >= 2 else 0, j_min)
    if j > 2 * k:
        raise ReductionError(f"order {order} with m = {m} matched frequencies leaves "
                             f"{2 * k} continued-fraction terms, fewer than the j = {j_min} "
                             "needed about infinity; raise the order or match fewer "
                             "frequencies")
    return 2 * k - j, j


def _crossover_grid(freqs_hz, count=800):
    f = np.asarray(freqs_hz, float)
    lo = f[f > 0][0]
    return np.geomspace(lo, 10 * f[-1], count)


def phase_crossovers(H, freqs_hz):
    """Frequencies (Hz) where H(j 2 pi f) is real and negative (phase -180 deg mod 360),
    refined by root finding on Im H; most critical (largest |H|) first."""
    from scipy.optimize import brentq
    f = np.asarray(freqs_hz, float)
    v = H(2j * np.pi * f)
    out = []
    for k in range(len(f) - 1):
        if v.imag[k] == 0 and v.real[k] < 0:
            out.append(float(f[k]))
        elif v.imag[k] * v.imag[k + 1] < 0 and (v.real[k] < 0 or v.real[k + 1] < 0):
            fc = brentq(lambda x: H(2j * np.pi * x).imag, f[k], f[k + 1], xtol=1e-12)
            if H(2j * np.pi * fc).real < 0:
                out.append(float(fc))
    return sorted(out, key=lambda x: -abs(H(2j * np.pi * x)))


def select_frequencies(tf, m, freqs_hz, crossover_hz=None):
    """The seed's "desirable points": the peaks of |G| on ``freqs_hz`` (largest first) and the
    phase-crossover frequencies (G real negative, phase -180 deg mod 360, which set the gain
    margin of a loop around G), searched on ``crossover_hz`` (default: from the band's
    lowest frequency to 10 x its highest, since a structure's phase often crosses -180 deg
    only above the band); interleaved peak, crossover, peak, ..., refined beyond the grid
    (local maximisation, root of Im G); filled, if fewer than m exist, with frequencies
    spread geometrically over the band. Returns m frequencies (Hz, ascending) and kinds."""
    f = np.asarray(freqs_hz, float)
    peaks, _ = _points(tf, f)
    cross = phase_crossovers(tf, _crossover_grid(f) if crossover_hz is None else crossover_hz)
    chosen, kinds = [], []
    pool = []
    for k in range(max(len(peaks), len(cross))):
        if k < len(peaks):
            pool.append((peaks[k], "peak"))
        if k < len(cross):
            pool.append((cross[k], "phase crossover"))
    for fr, kind in pool:
        if len(chosen) == m:
            break
        if all(abs(fr - c) > 1e-3 * fr for c in chosen):
            chosen.append(fr)
            kinds.append(kind)
    if len(chosen) < m:
        for fr in np.geomspace(f[0] if f[0] > 0 else f[1], f[-1], m + 2)[1:-1]:
            if len(chosen) == m:
                break
            if all(abs(np.log(fr / c)) > 0.05 for c in chosen):
                chosen.append(float(fr))
                kinds.append("fill")
    order = np.argsort(chosen)
    return [chosen[k] for k in order], [kinds[k] for k in order]


def _cf_form(tf):
    """(a0, nu, direct): the seed's expansion applies directly to G (``direct``) when G is
    strictly proper with t_0 = G(0) != 0 and t_1 != 0 (h_1 and h_2 finite). Otherwise
    G = a0 + s^nu G'(s) with a0 = G(0), nu the index of the first nonzero t_k, k >= 1
    (t_1 = 0 for every transmissibility: G = 1 + s^2 c X b), or a0 = 0 and nu the zero's
    multiplicity for G(0) = 0; the expansion is then applied to G'."""
    lam = np.abs(tf.poles())
    w = float(lam[lam > 0].min())
    count = 8
    while True:
        t = tf._series("taylor", count, w)
        nz = [k for k in range(1, count) if t[k] != 0]
        if nz:
            break
        if count > 2 * tf.n + 3:
            raise ReductionError("G is constant (b or c is zero?)")
        count *= 2
    t0, nu = t[0], nz[0]
    if t0 != 0 and nu == 1 and tf.D == 0:
        return t0, 0, True
    if t0 == 0:
        nu = tf.zero_multiplicity_at_origin()
    return _F(float(t0)), nu, False


@single_blas_thread()
def reduce_cf(tf: TransferFunction, order=None, i=None, j=None, match_hz=None, m=None,
              freqs_hz=None, route="auto", scale=None) -> ReducedModel:
    """Continued-fraction reduction with frequency matching (the seed's second note).

    Steps (the seed's Eq. 1-11 and the back-substitution it stops before):

    1. Expand G(s) about s = 0 for ``i`` (even) terms,
       G = [h1 + [h2/s + [... + [h_i/s + H_N/H_D]^-1 ...]^-1]^-1 (Eq. 3-5);
    2. reverse the remainder's coefficient sequences and expand about s = infinity for ``j``
       (even) terms, H_N/H_D = [E1 s + [E2 + [... + [E_j + F_N/F_D]^-1 ...]^-1 (Eq. 6-8);
    3. replace F_N/F_D by T_N/T_D = (p^(m-1) + ... + y0)/(x_m p^m + ... + x0) (y_{m-1} = 1,
       the printed "I"; Eq. 9-10) whose 2m unknowns solve the 2m real equations
       T(j w_k) = F(j w_k), k = 1..m (Eq. 11), F(j w_k) obtained from G(j w_k) by inverting
       the continued fraction;
    4. back-substitute: R(s) = (d0 + .. + d_{r-1} s^(r-1)) / (c0 + .. + c_r s^r) (Eq. 2).

    **Order relation (inferred; the text stops at Eq. 11): r = (i + j)/2 + m.** Each pair of
    terms about s = 0 lowers the remainder's denominator degree by one (Eq. 4-5: n -> n - i/2),
    each pair about infinity likewise (Eq. 7-8: n - (i+j)/2), so the truncated fractions carry
    (i + j)/2 poles and the order-m T_N/T_D adds m. Counting conditions gives the same: a
    strictly proper [r-1/r] rational function has 2r free coefficients; i time moments, j
    Markov parameters and m complex values (2m real conditions) are 2r conditions. Moreover R
    is then *the unique* rational function of that type meeting them: the numerator of
    R1 - R2 for two such functions has degree <= 2r - 1 - j (matching at infinity) yet vanishes
    i times at 0 and at +-j w_k, i + 2m = 2r - j zeros - so it is identically zero. Hence the
    continued fraction (a Routh-array algorithm) and a linear multipoint-Pade solve define the
    same R, and the properties checked in the tests follow: R reproduces G's time moments
    t_0..t_{i-1}, its coefficients of s^-1..s^-j about infinity (Markov parameters; with
    j >= rho, G's relative degree, R has relative degree rho too), and G(j w_k) in magnitude
    and phase. Stability
    of R is *not* guaranteed (a Pade-type property); ``info['stable']`` reports it and a
    warning is issued when R has a pole with Re >= 0.

    Options: ``order`` r; ``match_hz`` the matching frequencies (Hz; m = len), or ``m`` with
    the frequencies chosen by :func:`select_frequencies` on ``freqs_hz`` (resonance peaks
    and phase-crossover frequencies, the seed's suggestion). Missing i/j follow
    :func:`default_cf_terms` (j = 2, or nu, the rest about s = 0). Without match_hz or m,
    m = min(2, r). i and j must be even (as in the seed).

    Outside the seed's form. The seed's G (Eq. 1) is strictly proper and its Routh array
    needs G(0) != 0 (h_1) and t_1 != 0 (h_2). A transmissibility (seat acceleration to an
    absolute acceleration) has G = 1 + s^2 c X(s) b, so t_1 = 0 and the expansion breaks
    down at h_2; an acceleration output of a force input has G(0) = 0 and a direct term.
    Then G = a0 + s^nu G'(s) with a0 = G(0) and nu the index of the first nonzero t_k
    (k >= 1), G' (finite and nonzero at 0, strictly proper) is reduced as above and
    R = a0 + s^nu R'. R keeps G(0) and the vanishing t_1..t_{nu-1} exactly and reproduces
    t_nu..t_{nu+i-1}; it is proper like G only if j >= nu (then R(inf) = G(inf)), which is
    required; about infinity it reproduces G's coefficients of s^0..s^-(j-nu).

    Routes (identical coefficients; chosen by ``route``): ``routh`` - the literal Routh array
    on the exact num/den (:meth:`TransferFunction.rational`, up to 12 DOF); ``series`` - the
    same recursions on the time-moment and Markov series of G computed from the second-order
    matrices, plus F(j w_k) from G(j w_k): no polynomial of G is formed, so the full 78-DOF
    model is reduced directly (no pre-reduction). ``auto``: routh when exact, else series.
    All continued-fraction arithmetic is exact (Fractions) in the scaled variable
    p = s / ``scale`` (default: 2 pi times the geometric mean of the matching frequencies).
    """
    t0 = time.perf_counter()
    if freqs_hz is None:
        freqs_hz = _default_grid(tf)
    if match_hz is not None:
        match_hz = [float(x) for x in np.atleast_1d(match_hz)]
        if any(x <= 0 for x in match_hz):
            raise ReductionError("matching frequencies must be > 0 Hz")
        if m is not None and m != len(match_hz):
            raise ReductionError(f"m = {m} but {len(match_hz)} matching frequencies given")
        m = len(match_hz)
        kinds = ["given"] * m
    a0, nu, direct = _cf_form(tf)
    j_need = 0 if direct else nu + (nu % 2)
    if m is None:
        if order is not None and i is not None and j is not None:
            m = order - (i + j) // 2
        elif order is not None:
            jj = j if j is not None else j_need
            m = max(0, min(2, order - ((i or 0) + jj) // 2))
        else:
            m = 2
    if order is None:
        if i is None or j is None:
            raise ReductionError("give the order r, or i and j")
        order = (i + j) // 2 + m
    if i is None and j is None:
        i, j = default_cf_terms(order, m, j_need)
    elif i is None:
        i = 2 * (order - m) - j
    elif j is None:
        j = 2 * (order - m) - i
    for name, v in (("i", i), ("j", j)):
        if v < 0 or v % 2:
            raise ReductionError(f"{name} = {v}: the number of continued-fraction terms must "
                                 "be an even number >= 0")
    if m < 0 or (i + j) // 2 + m != order:
        raise ReductionError(f"order r = {order} must equal (i + j)/2 + m = ({i} + {j})/2 + {m}")
    if order < 1:
        raise ReductionError("order must be >= 1")
    if order >= tf.n_states:
        raise ReductionError(f"order {order} is not a reduction of a {tf.n_states}-state "
                             "model")
    if match_hz is None:
        match_hz, kinds = select_frequencies(tf, m, freqs_hz) if m else ([], [])
    if not direct and j < nu:
        zeros = f", t_1..t_{nu - 1} = 0" if nu > 1 else ""
        raise ReductionError(
            f"G = {float(a0):.6g} + s^{nu} G'(s) (the seed's form does not apply{zeros}): "
            f"R = {float(a0):.6g} + s^{nu} R'(s) needs j >= {nu} terms about infinity to be "
            "proper like G; raise j")
    w = 2 * np.pi * np.array(match_hz)
    if scale is None:
        if m:
            scale = float(np.exp(np.mean(np.log(w))))
        else:
            t2 = tf.taylor(nu + 2)
            scale = abs(t2[nu] / t2[nu + 1]) if t2[nu + 1] and t2[nu] else 1.0
    if route == "auto":
        route = "routh" if tf.n <= MAX_EXACT_DOF else "series"
    R = _cf_assemble(tf, order, i, j, match_hz, float(scale), route)
    R.info.update({"match_kinds": kinds, "seconds": time.perf_counter() - t0})
    if not R.stable:
        warnings.warn(f"continued-fraction model of order {order} (i={i}, j={j}, match "
                      f"{', '.join(f'{x:.3g}' for x in match_hz)} Hz) is unstable", stacklevel=2)
    return R


def _cf_coefficients(tf, i, j, scale, route):
    """(h, E, remainder) of the expansion of G (or of G' for G = a0 + s^nu G') in
    p = s / scale; ``remainder(p_k, G(s_k))`` gives F(p_k). Cached on the TransferFunction."""
    key = ("cf", i, j, scale, route)
    if key not in tf._cache:
        try:
            tf._cache[key] = _cf_coefficients_uncached(tf, i, j, scale, route)
        except ReductionError as exc:
            tf._cache[key] = exc
    if isinstance(tf._cache[key], Exception):
        raise tf._cache[key]
    return tf._cache[key]


def _cf_coefficients_uncached(tf, i, j, scale, route):
    a0, nu, direct = _cf_form(tf)
    shift = 0 if direct else nu
    if route == "routh":
        rat = tf.rational(exact=True)
        sc = _F(scale)
        num = [x * sc ** k for k, x in enumerate(rat.num_exact)]
        den = [x * sc ** k for k, x in enumerate(rat.den_exact)]
        if not direct:
            num = _padd(num, _pscale(den, -a0))
            num = num + [Fraction(0)] * max(0, nu - len(num))
            big = max(abs(x) for x in num) or 1
            if any(abs(num[k]) > 1e-8 * big for k in range(nu)):
                raise ReductionError("internal: G - G(0) does not vanish to the expected order "
                                     "at s = 0")
            num = _trim(num[nu:])
        h, E, FN, FD = cauer_routh(num, den, i, j)

        def remainder(p, g):
            return _peval(FN, complex(p)) / _peval(FD, complex(p))
    elif route == "series":
        taylor = [Fraction(x) for x in tf._series("taylor", i + shift + 1, scale)]
        taylor = taylor if direct else taylor[shift:]
        # terms needed: the expansions keep the count of known terms except that each E step
        # uses one, and the first pair about 0 lifts the valuation v0 of G' to 1
        rho = tf.relative_degree()
        v0 = rho if direct else (nu if a0 != 0 else rho + nu)
        count = max(v0 + max(j + 2, v0 + 1) + 2 - shift, 2)
        while True:
            mk = list(tf._series("markov", count, scale))
            if not direct:                 # G' = (G - a0) z^nu
                mk[0] -= a0
                mk = [Fraction(0)] * nu + mk
            try:
                h, E = cauer_series(taylor[:max(i, 1)], mk, i, j)
                break
            except _NotEnoughTerms:
                if count > 8 * tf.n + 40:
                    raise ReductionError("not enough Markov parameters for the expansion "
                                         "about infinity") from None
                count *= 2

        def remainder(p, g):
            g = g if direct else (g - float(a0)) / p ** nu
            return _cf_remainder_value(g, p, h, E)
    else:
        raise ReductionError(f"unknown route '{route}' (auto, routh, series)")
    return h, E, remainder


def _cf_assemble(tf, order, i, j, match_hz, scale, route, G_at=None):
    """Steps 3-4 for given i, j and matching frequencies: fit T_N/T_D (Eq. 11), back-substitute,
    R = a0 + p^nu R' when G is not in the seed's form; a ReducedModel."""
    a0, nu, direct = _cf_form(tf)
    h, E, remainder = _cf_coefficients(tf, i, j, scale, route)
    m = len(match_hz)
    w = 2 * np.pi * np.asarray(match_hz, float)
    pk = 1j * w / scale
    Gk = tf(1j * w) if G_at is None else np.array([G_at(x) for x in match_hz])
    Fk = [remainder(p, g) for p, g in zip(pk, Gk, strict=False)]
    TN, TD = _fit_remainder(pk, Fk, m)
    N, Dn = _back_substitute(h, E, TN, TD)   # exact: keeps R's structural zeros exact
    if not direct:                         # R = a0 + p^nu R'
        N = _padd(_pshift(N, nu), _pscale(Dn, a0))
    num_p, den_p = _poly_desc(N), _poly_desc(Dn)
    lead = den_p[0]
    num_p, den_p = num_p / lead, den_p / lead
    if len(den_p) - 1 != order or not np.all(np.isfinite(den_p)):
        raise ReductionError(f"the back-substituted R has order {len(den_p) - 1}, not {order} "
                             "(a degenerate expansion); change i, j or the frequencies")
    A, B, C, Dm = _realize(num_p, den_p)
    R = ReducedModel("cf", order, A * scale, B * scale, C, Dm, num_p=num_p, den_p=den_p,
                     scale=scale)
    R.info.update({"i": i, "j": j, "m": m, "match_hz": [float(x) for x in match_hz],
                   "h": [float(x) for x in h], "E": [float(x) for x in E],
                   "T_N": [float(x) for x in TN], "T_D": [float(x) for x in TD],
                   "route": route, "scale_rad_s": scale,
                   "form": "seed" if direct else f"G(0) + s^{nu} G'", "stable": R.stable})
    return R


@single_blas_thread()
def reduce_cf_search(tf: TransferFunction, order, freqs_hz=None, route="auto", max_fill=4,
                     max_m=None):
    """The seed leaves i, j, m and the matching points free; this picks them. Candidates: the
    phase crossover (always kept when G has one: it fixes the loop's gain margin, the seed's
    point), the resonance peaks, and ``max_fill`` frequencies spread geometrically over the
    band; every subset size m <= min(order, max_m) and every even split i + j = 2(order - m)
    allowed by G's form. Returned: the *stable* R with the smallest max |G - R| / max |G|
    over ``freqs_hz`` (info['search'] lists how many candidates were tried, stable, and the
    runner-up). Raises ReductionError when no candidate is stable."""
    import itertools
    t0 = time.perf_counter()
    if not 1 <= order < tf.n_states:
        raise ReductionError(f"order {order} outside 1..{tf.n_states - 1}")
    f = _default_grid(tf) if freqs_hz is None else np.asarray(freqs_hz, float)
    _, nu, direct = _cf_form(tf)
    j_need = 0 if direct else nu + (nu % 2)
    peaks = [x for x, k in zip(*_points(tf, f), strict=False) if k == "peak"]
    cross = phase_crossovers(tf, _crossover_grid(f))
    fills = [float(x) for x in np.geomspace(f[f > 0][0], f[-1], max_fill + 2)[1:-1]]
    forced = cross[:1]
    optional = [(x, "peak") for x in peaks[:3]] + [(x, "fill") for x in fills]
    optional = [(x, k) for x, k in optional if all(abs(x - c) > 1e-3 * x for c in forced)]
    if route == "auto":
        route = "routh" if tf.n <= MAX_EXACT_DOF else "series"
    scale = 2 * np.pi * float(np.exp(np.mean(np.log(f[f > 0][[0, -1]]))))
    g_band = tf(2j * np.pi * f)
    cache_G = {}

    def G_at(x):
        if x not in cache_G:
            cache_G[x] = tf(2j * np.pi * x)
        return cache_G[x]

    tried, n_stable, results = 0, 0, []
    top_m = order - j_need // 2 if max_m is None else min(max_m, order - j_need // 2)
    for m in range(len(forced), max(top_m, 0) + 1):
        for extra in itertools.combinations(optional, m - len(forced)):
            pts = sorted([(x, "phase crossover") for x in forced] + list(extra))
            match = [x for x, _ in pts]
            kinds = [k for _, k in pts]
            for i in range(0, 2 * (order - m) + 1, 2):
                j = 2 * (order - m) - i
                if j < j_need:
                    continue
                tried += 1
                try:
                    R = _cf_assemble(tf, order, i, j, match, scale, route, G_at)
                except ReductionError:
                    continue
                if not R.stable:
                    continue
                n_stable += 1
                err = frequency_error(g_band, R(2j * np.pi * f), f)["rel_to_peak"]
                R.info["match_kinds"] = kinds
                results.append((err, R))
    if not results:
        raise ReductionError(f"no stable continued-fraction model of order {order} among "
                             f"{tried} candidates (i, j, matching points); try another order")
    results.sort(key=lambda t: t[0])
    err, R = results[0]
    R.info.update({"search": {"tried": tried, "stable": n_stable, "error": err,
                              "runner_up": None if len(results) < 2 else
                              {"error": results[1][0], "i": results[1][1].info["i"],
                               "j": results[1][1].info["j"],
                               "match_hz": results[1][1].info["match_hz"]}},
                   "seconds": time.perf_counter() - t0})
    return R


def _points(tf, f):
    """Peaks (largest first) of |G| on f, refined: (frequencies, kinds)."""
    key = ("peaks", float(f[0]), float(f[-1]), len(f))
    if key not in tf._cache:
        from scipy.optimize import minimize_scalar
        from scipy.signal import find_peaks
        mag = np.abs(tf.frequency_response(f))
        idx, _ = find_peaks(mag)
        peaks = []
        for k in idx[np.argsort(mag[idx])[::-1]]:
            lo, hi = f[max(k - 1, 0)], f[min(k + 1, len(f) - 1)]
            res = minimize_scalar(lambda x: -abs(tf(2j * np.pi * x)), bounds=(lo, hi),
                                  method="bounded", options={"xatol": 1e-10 * hi})
            peaks.append(float(res.x))
        tf._cache[key] = peaks
    peaks = tf._cache[key]
    return peaks, ["peak"] * len(peaks)


def _default_grid(tf):
    lam = np.abs(tf.poles())
    lam = lam[lam > 0]
    fmin = lam.min() / (2 * np.pi)
    return np.geomspace(fmin / 3, fmin * 30, 600)


# ----------------------------------------------------------------------------------------
# balanced truncation and modal truncation
# ----------------------------------------------------------------------------------------
def _sqrt_factor(P):
    """A factor L with P = L L^T for a symmetric positive semidefinite P (eigenvalues below
    rounding clipped to zero; Cholesky fails on numerically singular gramians)."""
    P = 0.5 * (P + P.T)
    w, V = sla.eigh(P)
    w = np.clip(w, 0.0, None)
    return V * np.sqrt(w)[None, :]


@single_blas_thread()
def hankel_singular_values(tf):
    return _gramian_svd(tf)[2]


def _gramian_svd(tf):
    tf.check_stable("balanced truncation")
    A, B, C, D = tf.state_space()
    lam = np.abs(tf.poles())
    w0 = float(np.exp(np.mean(np.log(lam[lam > 0]))))
    # frequency-scaled (A/w0, B/sqrt w0, C/sqrt w0): same Hankel singular values, better
    # conditioned Lyapunov equations for stiff models
    As, Bs, Cs = A / w0, B / np.sqrt(w0), C / np.sqrt(w0)
    P = sla.solve_continuous_lyapunov(As, -Bs @ Bs.T)
    Q = sla.solve_continuous_lyapunov(As.T, -Cs.T @ Cs)
    Lp, Lq = _sqrt_factor(P), _sqrt_factor(Q)
    U, s, Vt = sla.svd(Lq.T @ Lp)
    return (As, Bs, Cs, D, w0), (Lp, Lq, U, Vt), s


@single_blas_thread()
def balanced_truncation(tf: TransferFunction, order) -> ReducedModel:
    """Square-root balanced truncation. Gramians P, Q from A P + P A^T + B B^T = 0 and
    A^T Q + Q A + C^T C = 0; P = Lp Lp^T, Q = Lq Lq^T; Lq^T Lp = U S V^T (S: Hankel singular
    values); T = Lp V_r S_r^-1/2, W = Lq U_r S_r^-1/2; R = (W^T A T, W^T B, C T, D).
    ``info['bound']`` = 2 sum of the discarded Hankel singular values >= ||G - R||_inf.
    Stable models only (see :meth:`TransferFunction.check_stable`)."""
    t0 = time.perf_counter()
    (As, Bs, Cs, D, w0), (Lp, Lq, U, Vt), s = _gramian_svd(tf)
    r = int(order)
    if not 1 <= r < len(s):
        raise ReductionError(f"order {r} outside 1..{len(s) - 1}")
    if s[r - 1] <= 1e-14 * s[0]:
        raise ReductionError(f"order {r} keeps Hankel singular values at rounding level "
                             f"({s[r - 1] / s[0]:.1e} of the largest); the model has fewer "
                             "significant states - lower the order")
    Sr = 1 / np.sqrt(s[:r])
    T = Lp @ Vt[:r].T * Sr[None, :]
    W = Lq @ U[:, :r] * Sr[None, :]
    Ar = W.T @ As @ T * w0
    Br = W.T @ Bs * np.sqrt(w0)
    Cr = Cs @ T * np.sqrt(w0)
    R = ReducedModel("bt", r, Ar, Br, Cr, np.array(D, float).reshape(1, 1))
    R.info.update({"hsv": s.tolist(), "bound": float(2 * s[r:].sum()),
                   "stable": R.stable, "seconds": time.perf_counter() - t0})
    return R


@single_blas_thread()
def modal_truncation(tf: TransferFunction, order, select="dominance",
                     dc_correction=False) -> ReducedModel:
    """Keep ``order`` states of the modal decomposition G = D + sum_k res_k / (s - lam_k)
    (complex pairs as real 2x2 blocks, overdamped modes as their real roots).

    ``select``: ``dominance`` (default) - modes by decreasing |res_k| / |Re lam_k| (the peak
    magnitude of the modal term, i.e. its H-infinity norm for a real pole and nearly so for a
    light-damped pair: the most controllable/observable modes at their own frequency);
    ``lowest`` - by increasing |lam_k| (the r/2 lowest modes of the textbook method). A pair
    is kept whole; when it does not fit in the remaining states, the next real root that
    does is taken. ``dc_correction``: add the discarded modes' static contribution to D
    (static correction, keeps G(0)); off by default - plain truncation."""
    t0 = time.perf_counter()
    tf.check_stable("modal truncation")
    A, B, C, D = tf.state_space()
    lam, V = sla.eig(A)
    Winv = np.linalg.inv(V)
    res = (C @ V)[0] * (Winv @ B)[:, 0]
    tol = 1e-9 * np.abs(lam).max()
    # group into modes: real roots and conjugate pairs (keep Im > 0 representative)
    modes = []
    used = np.zeros(len(lam), bool)
    for k in np.argsort(-lam.imag):
        if used[k]:
            continue
        if abs(lam[k].imag) <= tol:
            modes.append(([k], lam[k].real))
            used[k] = True
        elif lam[k].imag > 0:
            kc = int(np.argmin(np.abs(lam - np.conj(lam[k])) + used * 1e300))
            used[k] = used[kc] = True
            modes.append(([k, kc], lam[k]))
    def peak(ks):   # max |modal term| at s = 0, j Im(lam), j |lam| (its H-inf norm, nearly)
        lk, rk = lam[ks[0]], res[ks[0]]
        vals = []
        for s in (0.0, 1j * abs(lk.imag), 1j * abs(lk)):
            v = rk / (s - lk)
            if len(ks) == 2:
                v = v + np.conj(rk) / (s - np.conj(lk))
            vals.append(abs(v))
        return max(vals)

    if select == "dominance":
        key = [-peak(ks) for ks, _ in modes]
    elif select == "lowest":
        key = [abs(lam[ks[0]]) for ks, _ in modes]
    else:
        raise ReductionError(f"unknown modal selection '{select}' (dominance, lowest)")
    r = int(order)
    if not 1 <= r < len(lam):
        raise ReductionError(f"order {r} outside 1..{len(lam) - 1}")
    kept, left = [], r
    for q in np.argsort(key, kind="stable"):
        ks, _ = modes[q]
        if len(ks) <= left:
            kept.append(q)
            left -= len(ks)
        if left == 0:
            break
    if left:
        raise ReductionError(f"cannot fill order {r} with whole modes (only complex pairs "
                             "remain); use an even order")
    blocks, Bs, Cs = [], [], []
    for q in kept:
        ks, _ = modes[q]
        lk, rk = lam[ks[0]], res[ks[0]]
        if len(ks) == 1:
            blocks.append(np.array([[lk.real]]))
            Bs.append([1.0])
            Cs.append([rk.real])
        else:
            sg, om = lk.real, lk.imag
            blocks.append(np.array([[sg, om], [-om, sg]]))
            Bs.append([1.0, 0.0])
            Cs.append([2 * rk.real, 2 * rk.imag])
    Ar = sla.block_diag(*blocks)
    Br = np.concatenate(Bs)[:, None]
    Cr = np.concatenate(Cs)[None, :]
    Dr = float(D[0, 0])
    if dc_correction:
        disc = [k for q in range(len(modes)) if q not in kept for k in modes[q][0]]
        Dr += float(np.real(sum(-res[k] / lam[k] for k in disc)))
    R = ReducedModel("modal", r, Ar, Br, Cr, np.array([[Dr]]))
    R.info.update({"select": select, "dc_correction": dc_correction,
                   "kept_poles": [complex(lam[modes[q][0][0]]) for q in kept],
                   "kept_frequencies_hz": [float(abs(lam[modes[q][0][0]]) / (2 * np.pi))
                                           for q in kept],
                   "stable": R.stable, "seconds": time.perf_counter() - t0})
    return R


METHODS = ("cf", "bt", "modal")


def reduce(tf: TransferFunction, order, method="cf", **options) -> ReducedModel:
    """Reduce G to ``order`` by ``method`` (cf, bt, modal); options go to the method."""
    if method == "cf":
        return reduce_cf(tf, order, **options)
    if method == "bt":
        return balanced_truncation(tf, order)
    if method == "modal":
        return modal_truncation(tf, order, **options)
    raise ReductionError(f"unknown reduction method '{method}' (cf, bt, modal, all)")


# ----------------------------------------------------------------------------------------
# errors and robustness
# ----------------------------------------------------------------------------------------
def frequency_error(G, R, freqs_hz) -> dict:
    """Error of R against G over a band (both callables of s, or arrays of values).

    ``rel_to_peak`` = max_f |G - R| / max_f |G| (an H-infinity norm estimate on the grid,
    normalised); ``rel_pointwise`` = max_f |G - R| / |G|; ``abs`` = max_f |G - R|."""
    f = np.asarray(freqs_hz, float)
    g = G if isinstance(G, np.ndarray) else G(2j * np.pi * f)
    r = R if isinstance(R, np.ndarray) else R(2j * np.pi * f)
    e = np.abs(g - r)
    return {"abs": float(e.max()), "rel_to_peak": float(e.max() / np.abs(g).max()),
            "rel_pointwise": float(np.max(e / np.abs(g)))}


def gain_margin(H, freqs_hz):
    """(gain margin, phase-crossover frequency Hz) of a loop transfer H: the smallest 1/|H|
    where H is real negative on the grid (refined); (inf, None) when it never is."""
    cross = phase_crossovers(H, freqs_hz)
    if not cross:
        return math.inf, None
    return 1 / abs(H(2j * np.pi * cross[0])), cross[0]


def closed_loop_poles(R, k):
    """Poles of the unity-feedback loop k R / (1 + k R): eigenvalues of A - k B C / (1 + k D)
    (works for the full TransferFunction and for a ReducedModel)."""
    A, B, C, D = R.state_space() if isinstance(R, TransferFunction) else (R.A, R.B, R.C, R.D)
    d = float(np.asarray(D).ravel()[0])
    return np.linalg.eigvals(A - k * B @ C / (1 + k * d))


@single_blas_thread()
def robustness(model, input, output, order, parameter, factors=(0.7, 1.0, 1.3),
               methods=METHODS, freqs_hz=None, match_hz=None, p=None, cf_options=None,
               gain_fraction=0.5) -> dict:
    """Reduction under parameter variation - the point of the seed's second note.

    The seed: methods that assume constant parameters can give reduced models that are
    accurate at one parameter set yet whose *closed loop* is unacceptable when the parameters
    vary; matching the frequency response at control-relevant points (the phase-crossover
    frequency, the resonance peak) reduces that effect. Our reading, and what is reported
    for each method and each value ``factor x nominal`` of ``parameter``:

    * ``rereduced_*``: the varied full model G_p is reduced by the method with the same
      settings (CF: :func:`reduce_cf` with ``cf_options``/``match_hz``, or, when neither
      fixes i, j or the points, :func:`reduce_cf_search` on G_p, so the phase crossover and
      the peaks are those of the varied model) -
      is the method uniformly good across the parameter range? Errors of R_p against G_p
      over the band (:func:`frequency_error`, relative to the peak of |G_p|).
    * ``fixed_*``: the model reduced at the nominal parameters, R_0, against G_p - what a
      design model fixed at nominal sees; compare ``parameter_effect`` = the same error of
      the nominal *full* model G_0 (the part no reduction can remove).
    * closed loop: unity feedback around k G with k = ``gain_fraction`` x the gain margin of
      the nominal full model (a simple proportional design on the full model; the gain margin
      is searched up to 10 x the band). Reported: the gain margin and phase-crossover
      frequency each model predicts (``gm_*``, ``fpc_*``), whether the loop is stable
      (``cl_stable_*``, from the closed-loop poles) against the truth (``*_full``), and the
      closed-loop response error max |T_G - T_R| / max |T_G|, T = kG/(1 + kG), over the band
      (``cl_*``).

    Returns a dict with ``rows`` (one per method and factor) and the settings."""
    cf_options = dict(cf_options or {})
    if match_hz is not None:
        cf_options["match_hz"] = match_hz
    base = model.param_vector(p)
    names = list(model.parameters)
    if parameter not in names:
        from ..errors import did_you_mean
        raise ReductionError(f"no parameter '{parameter}'{did_you_mean(parameter, names)}")
    kp = names.index(parameter)

    def tf_at(factor):
        pv = np.array(base, float)
        pv[kp] *= factor
        return transfer_function(model, input, output, p=pv)

    G0 = tf_at(1.0)
    f = _default_grid(G0) if freqs_hz is None else np.asarray(freqs_hz, float)
    fx = _crossover_grid(f)
    s = 2j * np.pi * f
    gm0, fpc0 = gain_margin(G0, fx)
    kgain = gain_fraction * gm0 if math.isfinite(gm0) else 1.0

    def cl_resp(H):
        v = H(s)
        return kgain * v / (1 + kgain * v)

    def cl_stable(H):
        return bool(np.all(closed_loop_poles(H, kgain).real < 0))

    nominal = {}
    for meth in methods:
        try:
            nominal[meth] = _reduce_quiet(G0, order, meth, cf_options, f)
        except ReductionError as exc:
            nominal[meth] = exc
    rows = []
    for fac in factors:
        Gp = G0 if fac == 1.0 else tf_at(fac)
        gvals = Gp(s)
        param_eff = frequency_error(gvals, G0(s), f)
        gm_full, fpc_full = gain_margin(Gp, fx)
        Tg = cl_resp(Gp)
        base_row = {"factor": fac, "parameter": parameter,
                    "parameter_effect": param_eff["rel_to_peak"],
                    "gm_full": gm_full, "fpc_full": fpc_full, "cl_stable_full": cl_stable(Gp)}
        for meth in methods:
            row = {"method": meth, **base_row}
            try:
                Rp = nominal[meth] if fac == 1.0 else _reduce_quiet(Gp, order, meth,
                                                                     cf_options, f)
                if isinstance(Rp, Exception):
                    raise Rp
            except ReductionError as exc:
                row["error"] = str(exc)
                rows.append(row)
                continue
            e = frequency_error(gvals, Rp(s), f)
            gm_r, fpc_r = gain_margin(Rp, fx)
            row.update({"rereduced_rel_to_peak": e["rel_to_peak"],
                        "rereduced_rel_pointwise": e["rel_pointwise"],
                        "rereduced_stable": Rp.stable, "gm_rereduced": gm_r,
                        "fpc_rereduced": fpc_r, "cl_stable_rereduced": cl_stable(Rp),
                        "cl_rereduced": frequency_error(Tg, cl_resp(Rp), f)["rel_to_peak"]})
            if meth == "cf":
                row["match_hz"] = Rp.info["match_hz"]
            R0 = nominal[meth]
            if not isinstance(R0, Exception):
                e0 = frequency_error(gvals, R0(s), f)
                row.update({"fixed_rel_to_peak": e0["rel_to_peak"],
                            "cl_fixed": frequency_error(Tg, cl_resp(R0), f)["rel_to_peak"]})
            rows.append(row)
    return {"model": model.name, "input": input, "output": output, "order": order,
            "parameter": parameter, "nominal_value": float(base[kp]),
            "factors": list(factors), "loop_gain": kgain, "gm_nominal_full": gm0,
            "fpc_nominal_full": fpc0, "rows": rows}


def _reduce_quiet(tf, order, method, cf_options, freqs):
    """cf: reduce_cf with the given options, or reduce_cf_search when none of match_hz, m,
    i, j is given."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if method == "cf":
            opts = {k: v for k, v in (cf_options or {}).items() if v is not None}
            if any(k in opts for k in ("match_hz", "m", "i", "j")):
                return reduce_cf(tf, order, freqs_hz=freqs, **opts)
            return reduce_cf_search(tf, order, freqs, route=opts.get("route", "auto"))
        return reduce(tf, order, method)


__all__ = ["TransferFunction", "Rational", "ReducedModel", "ReductionError",
           "transfer_function", "reduce", "reduce_cf", "balanced_truncation",
           "modal_truncation", "hankel_singular_values", "reduce_cf_search", "cauer_routh",
           "cauer_series",
           "select_frequencies", "default_cf_terms", "frequency_error", "gain_margin",
           "phase_crossovers", "closed_loop_poles", "robustness"]
