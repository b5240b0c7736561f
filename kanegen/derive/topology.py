"""Stage 2 (derive): topology — the tree as integer arrays.

Bodies are numbered 1..N in an order where a parent precedes its children (0 is the ground),
as in Huston's finite-segment papers. ``lower_body[k]`` is the seeds' L1(k) (the adjacent lower
body), ``lower_body_arrays(n)`` gives L1, L2, ... Ln (Ln(k) = L1 applied n times), and
``path(k)`` the chain k -> ... -> 0. ``dof_parent`` is the same tree expanded to single DOFs
(each DOF's parent is the previous DOF of its joint or the last DOF of the nearest ancestor that
has one, -1 for none); the generated kernels factorise the mass matrix along it in O(n d^2)
instead of O(n^3).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..model.description import GROUND, ModelDescription


@dataclass(frozen=True)
class Topology:
    names: tuple            # body names, index k-1 for body k
    lower_body: tuple       # L1: parent number of body k (0 = ground), index k-1
    dof_start: tuple        # first coordinate index of each body's free DOFs
    dof_count: tuple        # number of free DOFs of each body
    dof_parent: tuple       # per coordinate: parent coordinate index, -1 for none
    coordinate_body: tuple  # per coordinate: body number (1-based)

    @property
    def n_bodies(self) -> int:
        return len(self.names)

    @property
    def n_dofs(self) -> int:
        return len(self.dof_parent)

    def number(self, name: str) -> int:
        return self.names.index(name) + 1

    def path(self, k: int) -> list:
        """Chain from body k down to the ground: [k, L1(k), L2(k), ..., 0]."""
        out = [k]
        while k != 0:
            k = self.lower_body[k - 1]
            out.append(k)
        return out

    def lower_body_arrays(self, order: int) -> list:
        """[L1, L2, ..., L_order]: Lj(k) is the body j steps below k (0 past the ground)."""
        arrays, current = [], list(range(1, self.n_bodies + 1))
        for _ in range(order):
            current = [0 if c == 0 else self.lower_body[c - 1] for c in current]
            arrays.append(tuple(current))
        return arrays

    def depth(self) -> int:
        return max(len(self.path(k)) - 1 for k in range(1, self.n_bodies + 1))

    def children(self, k: int) -> list:
        return [j + 1 for j, p in enumerate(self.lower_body) if p == k]


def build_topology(model: ModelDescription) -> Topology:
    """Arrays of a validated model whose bodies are in parent-first order."""
    names = tuple(b.name for b in model.bodies)
    index = {n: i + 1 for i, n in enumerate(names)}
    lower = tuple(0 if b.parent == GROUND else index[b.parent] for b in model.bodies)
    for k, p in enumerate(lower, start=1):
        if p >= k:
            raise ValueError("bodies must be in parent-first order (use read_model)")
    starts, counts, dof_parent, coord_body = [], [], [], []
    last_dof = {0: -1}   # body number -> index of its last DOF, or inherited from below
    n = 0
    for k, b in enumerate(model.bodies, start=1):
        free = [d for d in b.dofs if d.prescribed is None]
        starts.append(n)
        counts.append(len(free))
        prev = last_dof[lower[k - 1]]
        for _ in free:
            dof_parent.append(prev)
            coord_body.append(k)
            prev = n
            n += 1
        last_dof[k] = prev
    return Topology(names, lower, tuple(starts), tuple(counts), tuple(dof_parent),
                    tuple(coord_body))
