"""The linear system the linear analysis produces and model reduction takes and returns:
:class:`LinearSystem`, a MIMO state space

    x' = A x + B w,    y = C x + D w

(A n x n, B n x m, C p x n, D p x m, floats) with named inputs and outputs, and
:func:`linear_system`, its builder from a compiled model's small-oscillation equations and the
port names of :func:`kanegen.analysis.frf` (so its frequency response is exactly the FRF).

Naming follows python-control (A, B, C, D, ``frequency_response``, ``poles``), which is not
used. Frequencies in Hz (``frequency_response(f_hz)``, s = 2 pi i f); poles in rad/s; times in
s. Time responses are exact for the LTI system (scipy.signal, matrix exponential).

A SISO system built from second-order matrices keeps them in :attr:`LinearSystem.second_order`
(M, C, K, b, c, order, feed and the units), the form
:meth:`kanegen.analysis.reduction.TransferFunction.from_matrices` takes, so a reduction of the
system uses the exact series of the second-order model.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..linear import LinearModel
from .ports import resolve_ports


def _matrix(name, X, shape):
    """X as a 2-D float array of ``shape`` (None: any), or an InputError naming it."""
    try:
        X = np.array(X, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"LinearSystem: {name} must be a real matrix") from None
    if X.ndim == 0 and shape == (1, 1):
        X = X.reshape(1, 1)
    if X.ndim != 2:
        raise InputError(f"LinearSystem: {name} must be 2-D, got {X.ndim}-D shape {X.shape}")
    if shape is not None and X.shape != shape:
        raise InputError(f"LinearSystem: {name} has shape {X.shape}, expected {shape}")
    if not np.all(np.isfinite(X)):
        raise InputError(f"LinearSystem: {name} has non-finite entries")
    return X


def _names(what, names, count, prefix):
    if names is None:
        return [f"{prefix}{k}" for k in range(count)]
    names = [names] if isinstance(names, str) else [str(x) for x in names]
    if len(names) != count:
        raise InputError(f"LinearSystem: {len(names)} {what} names for {count} {what}s")
    return names


def ratio_unit(output_unit, input_unit):
    """'out / in' text of an output unit per input unit ('' when either is unknown)."""
    if not output_unit or not input_unit:
        return ""
    den = f"({input_unit})" if any(ch in input_unit for ch in "/ ") else input_unit
    return f"{output_unit} / {den}"


class LinearSystem:
    """x' = A x + B w, y = C x + D w (see module docstring).

    ``inputs``/``outputs``: names (default u0.., y0..); ``units``: p x m texts, output unit per
    input unit ('' where unknown); ``states``: names or None; ``second_order``: for a SISO
    system of a second-order model, the dict M, C, K, b, c, order, feed, input_unit,
    output_unit (else None); ``name``: the model's name.
    """

    def __init__(self, A, B, C, D=None, inputs=None, outputs=None, units=None, states=None,
                 name="", second_order=None):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.inputs, self.outputs, self.units, self.states = inputs, outputs, units, states
        self.name, self.second_order = name, second_order
        self.validate()

    def validate(self):
        """Convert A, B, C, D to float arrays and check their shapes and the names (InputError
        on a mismatch); fills default names and empty units."""
        A = np.array(self.A, dtype=float) if self.A is not None else None
        if A is None or A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise InputError("LinearSystem: A must be a square matrix, got shape "
                             f"{None if A is None else A.shape}")
        n = A.shape[0]
        self.A = _matrix("A", A, (n, n))
        B = np.array(self.B, dtype=float)
        B = B[:, None] if B.ndim == 1 else B
        self.B = _matrix("B", B, (n, B.shape[1]) if B.ndim == 2 else None)
        m = self.B.shape[1]
        C = np.array(self.C, dtype=float)
        C = C[None, :] if C.ndim == 1 else C
        self.C = _matrix("C", C, (C.shape[0], n) if C.ndim == 2 else None)
        p = self.C.shape[0]
        self.D = np.zeros((p, m)) if self.D is None else _matrix("D", self.D, (p, m))
        self.inputs = _names("input", self.inputs, m, "u")
        self.outputs = _names("output", self.outputs, p, "y")
        if self.states is not None:
            self.states = _names("state", self.states, n, "x")
        units = [[""] * m for _ in range(p)] if self.units is None else self.units
        if isinstance(units, str):
            units = [[units] * m for _ in range(p)]
        if len(units) != p or any(len(row) != m for row in units):
            raise InputError(f"LinearSystem: units must be {p} rows of {m} texts")
        self.units = [[str(u) for u in row] for row in units]
        if self.second_order is not None and (p, m) != (1, 1):
            raise InputError("LinearSystem: a second-order form belongs to a SISO system")

    # -- shape ----------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    def __repr__(self):
        return (f"LinearSystem({self.name or 'unnamed'}: {self.n_states} states, inputs "
                f"{self.inputs}, outputs {self.outputs})")

    # -- evaluation -----------------------------------------------------------------------
    def evaluate(self, s):
        """G(s) = C (s I - A)^-1 B + D at complex s (rad/s): shape (len(s), p, m)."""
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        out = np.empty((len(s), self.n_outputs, self.n_inputs), dtype=complex)
        eye = np.eye(self.n_states)
        for k, sk in enumerate(s):
            X = np.linalg.solve(sk * eye - self.A, self.B) if self.n_states else \
                np.zeros((0, self.n_inputs))
            out[k] = self.C @ X + self.D
        return out

    def frequency_response(self, f_hz):
        """G(j 2 pi f) at frequencies f in Hz: complex array shape (len(f), p, m)."""
        return self.evaluate(2j * np.pi * np.atleast_1d(np.asarray(f_hz, dtype=float)))

    def poles(self):
        """Eigenvalues of A (rad/s)."""
        return np.linalg.eigvals(self.A) if self.n_states else np.array([], dtype=complex)

    # -- time responses -------------------------------------------------------------------
    def to_scipy(self):
        """The :class:`scipy.signal.StateSpace` (A, B, C, D)."""
        from scipy import signal
        return signal.StateSpace(self.A, self.B, self.C, self.D)

    def _times(self, t):
        t = np.asarray(t, dtype=float).ravel()
        if not len(t) or np.any(np.diff(t) <= 0):
            raise InputError("times must be a non-empty increasing sequence (s)")
        return t

    def step(self, t):
        """Unit-step responses from rest, input j to output i at times t (s; t[0] is the step
        instant): shape (len(t), p, m). Exact (matrix exponential)."""
        from scipy import signal
        t = self._times(t)
        out = np.empty((len(t), self.n_outputs, self.n_inputs))
        for j in range(self.n_inputs):
            _, y = signal.step(self.siso_scipy(j), T=t)
            out[:, :, j] = np.asarray(y, dtype=float).reshape(len(t), self.n_outputs)
        return out

    def impulse(self, t):
        """Unit-impulse responses from rest at times t (s): shape (len(t), p, m). Refused
        (InputError) where D != 0, whose response contains a Dirac impulse."""
        from scipy import signal
        t = self._times(t)
        if np.any(self.D != 0):
            raise InputError("the impulse response of an output with direct feedthrough "
                             "contains a Dirac impulse; use a displacement or velocity output")
        out = np.empty((len(t), self.n_outputs, self.n_inputs))
        for j in range(self.n_inputs):
            _, y = signal.impulse(self.siso_scipy(j), T=t)
            out[:, :, j] = np.asarray(y, dtype=float).reshape(len(t), self.n_outputs)
        return out

    def siso_scipy(self, i_in):
        """scipy StateSpace of input ``i_in`` to every output."""
        from scipy import signal
        return signal.StateSpace(self.A, self.B[:, [i_in]], self.C, self.D[:, [i_in]])

    # -- channels -------------------------------------------------------------------------
    def siso(self, i_out=0, i_in=0) -> LinearSystem:
        """The channel input ``i_in`` -> output ``i_out`` (indices or names) as a SISO
        system (the same states; the second-order form when this system has one)."""
        i_out = self._index(i_out, self.outputs, "output")
        i_in = self._index(i_in, self.inputs, "input")
        return LinearSystem(self.A, self.B[:, [i_in]], self.C[[i_out]],
                            self.D[[i_out]][:, [i_in]], [self.inputs[i_in]],
                            [self.outputs[i_out]], [[self.units[i_out][i_in]]], self.states,
                            self.name, self.second_order)

    @staticmethod
    def _index(key, names, what):
        if isinstance(key, str):
            if key not in names:
                raise InputError(f"no {what} '{key}'; the system has {', '.join(names)}")
            return names.index(key)
        k = int(key)
        if not -len(names) <= k < len(names):
            raise InputError(f"{what} index {k} outside 0..{len(names) - 1}")
        return k % len(names)


def linear_system(model, inputs, outputs, lin: LinearModel | None = None, p=None):
    """The small-oscillation model of a compiled model as a LinearSystem from input and output
    specs (a spec or a list; those of :func:`kanegen.analysis.frf`). States
    x = (q - q0, u) (coordinates and their rates, as :meth:`LinearModel.state_matrices`);
    an acceleration output reads c . u' = c (A x + B w)[n:], plus the ground acceleration for
    an absolute acceleration of a ground-acceleration input. A SISO system keeps its
    second-order form (:attr:`LinearSystem.second_order`)."""
    inputs = [inputs] if isinstance(inputs, str) else list(inputs)
    outputs = [outputs] if isinstance(outputs, str) else list(outputs)
    if not inputs or not outputs:
        raise InputError("linear_system needs at least one input and one output")
    lin = lin or model.linearize(p=p)
    ins, outs, feed = resolve_ports(model, lin, inputs, outputs, p)
    n = lin.n
    A, _ = lin.state_matrices()
    b = np.column_stack([c.vector for c in ins])
    B = np.vstack([np.zeros((n, len(ins))), lin.mass_inverse @ b])
    C = np.zeros((len(outs), 2 * n))
    D = feed.copy()
    for i, o in enumerate(outs):
        if o.order == 0:
            C[i, :n] = o.vector
        elif o.order == 1:
            C[i, n:] = o.vector
        else:
            C[i] = o.vector @ A[n:]
            D[i] += o.vector @ B[n:]
    units = [[ratio_unit(o.unit, c.unit) for c in ins] for o in outs]
    states = list(lin.coordinates) + [f"{q}.velocity" for q in lin.coordinates]
    second = None
    if len(ins) == len(outs) == 1:
        second = {"M": lin.M, "C": lin.C, "K": lin.K, "b": ins[0].vector, "c": outs[0].vector,
                  "order": outs[0].order, "feed": float(feed[0, 0]),
                  "input_unit": ins[0].unit, "output_unit": outs[0].unit}
    return LinearSystem(A, B, C, D, inputs, outputs, units, states, model.name, second)
