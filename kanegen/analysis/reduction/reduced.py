"""The result of every reduction method: a reduced SISO model R(s) (:class:`ReducedModel`, a
:class:`~kanegen.analysis.system.LinearSystem`), and the controllable canonical realization of a
num/den (:func:`realize`).

s in rad/s; ``frequency_response`` takes Hz. A continued-fraction model keeps its exact
num/den in the scaled variable p = s / ``scale`` (``scale`` in rad/s).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ..system import LinearSystem, ratio_unit
from .errors import ReductionError
from .polynomials import series_quotient, trim


@dataclass
class ReducedModel(LinearSystem):
    """A reduced SISO model R(s). ``num``/``den``: highest power first, in s;
    (A, B, C, D): a real state space of order ``order``; ``info``: method-specific data
    (continued-fraction coefficients, Hankel singular values, kept modes, timings).

    A :class:`LinearSystem` (one input, one output, named after the full model's channel by
    the reduction methods): ``poles``, ``step``, ``impulse``, ``to_scipy``, ``siso``,
    ``n_states`` as there. Only :meth:`frequency_response` keeps its SISO shape (len(f),)
    of before; ``LinearSystem.frequency_response(R, f)`` gives the (len(f), 1, 1) form."""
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
    inputs: list = None
    outputs: list = None
    units: list = None
    states: list = None
    name: str = ""
    second_order: dict = None

    def __post_init__(self):
        self.validate()
        if self.n_inputs != 1 or self.n_outputs != 1:
            raise ReductionError("a ReducedModel is SISO (one input, one output)")

    def label(self, tf):
        """Name the input, output and units after the full model ``tf`` (a TransferFunction);
        returns self."""
        self.inputs, self.outputs = [tf.input or "u0"], [tf.output or "y0"]
        self.units = [[ratio_unit(tf.output_unit, tf.input_unit)]]
        self.name = tf.name
        return self

    def __call__(self, s):
        """R at complex s (rad/s), a scalar or an array."""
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
        """R(j 2 pi f) at frequencies f in Hz (shape of f: the SISO form)."""
        return self(2j * np.pi * np.asarray(freqs_hz, dtype=float))

    def poles(self):
        """Eigenvalues of A (rad/s)."""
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
        from scipy.signal import ss2tf  # heavy import, only for a state-space model
        num, den = ss2tf(self.A, self.B, self.C, self.D)
        return np.atleast_1d(num[0]), np.atleast_1d(den)

    def taylor(self, count, scale=1.0):
        """Taylor coefficients about s = 0 in (s/scale)^k (compare TransferFunction.taylor)."""
        num, den = self._p_polys(scale)
        return np.array([float(v) for v in series_quotient(num, den, count)])

    def markov(self, count, scale=1.0):
        """Coefficients of (scale/s)^k about s = infinity (compare TransferFunction.markov)."""
        num, den = self._p_polys(scale)
        r = len(den) - 1
        # R = num/den = z^(r - deg num) * rev(num)(z) / rev(den)(z) in z = 1/p
        numr = list(reversed(num))
        denr = list(reversed(den))
        shift = r - (len(num) - 1)
        ser = series_quotient(numr, denr, max(count - shift, 0))
        out = [Fraction(0)] * shift + ser
        return np.array([float(v) for v in out[:count]])

    def _p_polys(self, scale):
        num, den = self.tf()
        a = [Fraction(float(x)) * Fraction(float(scale)) ** k
             for k, x in enumerate(reversed(num))]
        d = [Fraction(float(x)) * Fraction(float(scale)) ** k
             for k, x in enumerate(reversed(den))]
        return trim(a), trim(d)


def realize(num, den):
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
