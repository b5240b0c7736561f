"""Stage 6 (with simulation): the linearised small-oscillation model M0 x'' + C x' + K x = B w(t).

Produced by :meth:`kanegen.runtime.CompiledModel.linearize` from the same generated kernels as
the nonlinear equations (exact complex-step derivatives), so both forms come from one
derivation. Frequencies in Hz unless a name says rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla


@dataclass
class LinearModel:
    """M (kg...), C (N s/m...), K (N/m...), B (n x inputs) about the equilibrium q0."""
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B: np.ndarray
    q0: np.ndarray
    coordinates: list
    inputs: list
    name: str = ""

    @property
    def n(self) -> int:
        return self.M.shape[0]

    def undamped_modes(self):
        """Natural frequencies (Hz, ascending) and mass-normalised mode shapes (columns) of
        K phi = w^2 M phi."""
        Ks = 0.5 * (self.K + self.K.T)
        Ms = 0.5 * (self.M + self.M.T)
        w2, phi = sla.eigh(Ks, Ms)
        w = np.sqrt(np.clip(w2, 0.0, None))
        return w / (2 * np.pi), phi

    @cached_property
    def mass_inverse(self) -> np.ndarray:
        """M^-1 (computed once)."""
        return np.linalg.inv(self.M)

    def state_matrices(self):
        """First-order A (2n x 2n) and B (2n x inputs) for x = (q - q0, u): the one place the
        state space is built (simulation, exact solutions, time responses)."""
        n = self.n
        Minv = self.mass_inverse
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ self.K, -Minv @ self.C]])
        B = np.vstack([np.zeros((n, self.B.shape[1])), Minv @ self.B])
        return A, B

    def receptance(self, freqs_hz, input_index=0):
        """X(f) / W(f) for each coordinate (len(f) x n, complex): (K - w^2 M + i w C)^-1 B."""
        out = np.empty((len(freqs_hz), self.n), dtype=complex)
        b = self.B[:, input_index]
        for i, f in enumerate(np.asarray(freqs_hz, dtype=float)):
            w = 2 * np.pi * f
            out[i] = np.linalg.solve(self.K - w * w * self.M + 1j * w * self.C, b)
        return out
