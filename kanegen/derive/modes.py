"""Assumed-mode families of the elastic rods (:mod:`kanegen.derive.elastic`): the shapes
phi_i(xi) on xi = x / l in [0, 1], their values and slopes for the runtime, and their exact
dimensionless integrals, so that the Galerkin projection is a substitution, not quadrature."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from ..model.description import GROUND

FAMILY_DOC = {
    "sine": "sin((2i+1) pi xi / 2), i = 0..N-1: fixed-free eigenfunctions (seed, first rod)",
    "cosine_free": "cos(i pi xi), i = 0..N-1: free-free eigenfunctions (seed, rods 2..n)",
    "cosine_attached": "cos(i pi xi) - 1, i = 1..N: the free-free family with the base "
                       "displacement eliminated by the continuity constraint",
    "polynomial": "xi^i, i = 1..N: polynomials vanishing at the base",
    "polynomial_free": "xi^i, i = 0..N-1: polynomials with a free base",
}


@dataclass(frozen=True)
class ModeFamily:
    """Assumed-mode shapes of one rod. ``indices`` are the family's mode numbers i.

    Dimensionless integrals on [0, 1] (exact SymPy numbers): ``N[i][j] = int phi_i phi_j``,
    ``P[i] = int phi_i``, ``X[i] = int xi phi_i``, ``D[i][j] = int phi_i' phi_j'``,
    ``tip[i] = phi_i(1)``. On a rod of length l: int_0^l phi phi dx = l N, int phi dx = l P,
    int x phi dx = l^2 X, int phi' phi' dx = D / l.
    """
    name: str
    indices: tuple

    @property
    def n(self) -> int:
        return len(self.indices)

    def shape(self, i: int, xi) -> sp.Expr:
        """phi of mode number i at xi (SymPy)."""
        if self.name == "sine":
            return sp.sin((2 * i + 1) * sp.pi * xi / 2)
        if self.name == "cosine_free":
            return sp.cos(i * sp.pi * xi)
        if self.name == "cosine_attached":
            return sp.cos(i * sp.pi * xi) - 1
        return xi ** i

    def values(self, xi) -> np.ndarray:
        """phi_i(xi) for every mode (rows) at the points xi (numpy)."""
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        i = np.asarray(self.indices, dtype=float)[:, None]
        if self.name == "sine":
            return np.sin((2 * i + 1) * np.pi * xi / 2)
        if self.name == "cosine_free":
            return np.cos(i * np.pi * xi)
        if self.name == "cosine_attached":
            return np.cos(i * np.pi * xi) - 1
        return xi ** i

    def slopes(self, xi) -> np.ndarray:
        """d phi_i / d xi at the points xi (numpy)."""
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        i = np.asarray(self.indices, dtype=float)[:, None]
        if self.name == "sine":
            k = (2 * i + 1) * np.pi / 2
            return k * np.cos(k * xi)
        if self.name in ("cosine_free", "cosine_attached"):
            return -i * np.pi * np.sin(i * np.pi * xi)
        return np.where(i > 0, i * xi ** np.maximum(i - 1, 0), 0.0)

    @property
    def N(self):
        return _integrals(self.name, self.indices)[0]

    @property
    def P(self):
        return _integrals(self.name, self.indices)[1]

    @property
    def X(self):
        return _integrals(self.name, self.indices)[2]

    @property
    def D(self):
        return _integrals(self.name, self.indices)[3]

    @property
    def tip(self):
        return _integrals(self.name, self.indices)[4]


@lru_cache(maxsize=None)
def _integrals(name, indices):
    """Closed forms of the mode integrals (derivations in the comments)."""
    n = len(indices)
    S = sp.S
    N = [[S(0)] * n for _ in range(n)]
    D = [[S(0)] * n for _ in range(n)]
    P, X, tip = [S(0)] * n, [S(0)] * n, [S(0)] * n
    for a, i in enumerate(indices):
        if name == "sine":          # k = (2i+1) pi / 2: cos k = 0, sin k = (-1)^i
            k = (2 * i + 1) * sp.pi / 2
            N[a][a], D[a][a] = S.Half, k ** 2 / 2
            P[a], X[a], tip[a] = 1 / k, (-1) ** i / k ** 2, S((-1) ** i)
        elif name in ("cosine_free", "cosine_attached"):   # k = i pi
            k = i * sp.pi
            D[a][a] = k ** 2 / 2
            c_int = S(1) if i == 0 else S(0)                       # int cos(k xi)
            xc_int = S.Half if i == 0 else ((-1) ** i - 1) / k ** 2  # int xi cos(k xi)
            if name == "cosine_free":
                P[a], X[a], tip[a] = c_int, xc_int, S((-1) ** i)
            else:                                                  # cos - 1, i >= 1
                P[a], X[a], tip[a] = c_int - 1, xc_int - S.Half, S((-1) ** i - 1)
            for b, j in enumerate(indices):
                cc = (S(1) if i == j == 0 else S.Half if i == j else S(0))  # int cos cos
                if name == "cosine_free":
                    N[a][b] = cc
                else:   # int (cos_i - 1)(cos_j - 1) = cc - 0 - 0 + 1 (i, j >= 1)
                    N[a][b] = cc + 1
        else:                                                      # xi^i
            P[a], X[a], tip[a] = S(1) / (i + 1), S(1) / (i + 2), S(1)
            for b, j in enumerate(indices):
                N[a][b] = S(1) / (i + j + 1)
                D[a][b] = S(i * j) / (i + j - 1) if i and j else S(0)
    return N, P, X, D, tip


def mode_family(body) -> ModeFamily:
    """The mode family of a rod body from its ``shape`` and ``base`` settings."""
    rod = body.elastic
    on_ground = body.parent == GROUND
    free = rod.base == "free"
    name = {"seed": ("cosine_free" if free else "sine") if on_ground else "cosine_attached",
            "sine": "sine",
            "cosine": "cosine_free" if free else "cosine_attached",
            "polynomial": "polynomial_free" if free else "polynomial"}[rod.shape]
    start = 1 if name in ("cosine_attached", "polynomial") else 0
    return ModeFamily(name, tuple(range(start, start + rod.modes)))
