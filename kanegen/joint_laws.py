"""The joint laws a small-motion model keeps nonlinear, and what its linearisation drops.

A model without ``large_motion`` is simulated as M0 x'' + C x' + K x = B w + g: small-motion
kinematics, but the joint laws that have no part a linearisation may keep whole -- Coulomb
friction, cubic springs, quadratic dampers (-c2 |u| u), backlash (the spring acting outside a
gap only), bilinear springs (-dk min(q - rest, 0)) and the model's generalized forces (any
expression of a coordinate's q and u, ``[[generalized_force]]``) -- in full through
g(q, u) = F_laws(q, u) - F0 - kd (q - q0) - cd u. K and C hold the laws' first-order terms at
the equilibrium q0 (the complex step of the whole forcing); kd, cd are the same terms from the
same complex step of the laws alone (the kernels' ``joint_law_slopes``), so g is exactly what
the linear part leaves out, also at a kink: there both take the slope on the side of
increasing q or u (templates/kg_kinks.h). So inside a gap the gap's slope +k cancels the
spring's (no stiffness in the linear part; at the lower edge the same, at the upper edge the
side beyond it: the spring's k), at a bilinear spring's rest the q >= rest side (no extra
stiffness), and |u| u has no slope at u = 0. Units: N or N m per coordinate."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# the generalized-force kinds of those laws (kanegen.derive.kane.FORCE_KINDS)
NONLINEAR_LAW_KINDS = ("friction", "cubic_spring", "quadratic_damper", "gap", "bilinear_spring",
                       "generalized")


@dataclass
class JointLawRemainder:
    """g(q, u) = F_laws(q, u) - F0 - kd (q - q0) - cd u: what the linearisation of a model's
    nonlinear joint laws drops (N or N m per coordinate); see :func:`joint_law_remainder`."""
    laws: object          # (q, u) -> F_laws
    active: np.ndarray    # coordinates whose laws are not identically zero
    q0: np.ndarray
    F0: np.ndarray
    kd: np.ndarray
    cd: np.ndarray

    laws_along: object    # (Q, U) -> F_laws at every row: a trajectory in one C loop

    def __call__(self, q, u):
        return self.laws(q, u) - self.F0 - self.kd * (np.asarray(q) - self.q0) - self.cd * u

    def along(self, Q, U):
        """g at every row of the trajectory (Q, U) (samples x n)."""
        return (self.laws_along(Q, U) - self.F0 - (np.asarray(Q) - self.q0) * self.kd -
                np.asarray(U) * self.cd)


def joint_law_remainder(model, pv, q0):
    """The :class:`JointLawRemainder` of a compiled model (kanegen.runtime.CompiledModel) with
    the parameter vector ``pv`` about the equilibrium ``q0`` (each coordinate's law acts on its
    own q_i, u_i only), or None when the model has no such law with a nonzero parameter."""
    if not any(k in model.kinds for k in NONLINEAR_LAW_KINDS):
        return None
    n = model.n
    kernels = model.kernels

    def F_along(Q, U):   # the laws at every row of (Q, U): one C loop, no Python per sample
        Q = np.ascontiguousarray(Q, dtype=float).reshape(-1, n)
        out = np.empty_like(Q)
        kernels.joint_laws_trajectory(Q, np.ascontiguousarray(U, dtype=float).reshape(-1, n),
                                      pv, out)
        return out

    def F(q, u):
        return F_along(q, u)[0]
    zero = np.zeros(n)
    F0 = F(q0, zero).copy()
    kd, cd = np.empty(n), np.empty(n)
    kernels.joint_law_slopes(np.ascontiguousarray(q0, dtype=float), pv, kd, cd)
    # a law is there when it has a slope or moves with q and u somewhere: probed on both
    # sides (a bilinear spring acts below its rest only) and from 1e-3 to 10 times the
    # coordinate's scale (an equilibrium beyond a gap's edge sees a constant force nearby)
    scales = np.concatenate([s * np.array([1e-3, 1e-2, 1e-1, 1.0, 10.0]) for s in (1, -1)])
    probes = scales[:, None] * (1.0 + np.abs(q0))[None, :]
    moves = np.any(F_along(q0 + probes, probes) != F0, axis=0)
    active = np.where(moves | (kd != 0) | (cd != 0))[0]
    if not len(active):
        return None
    return JointLawRemainder(F, active, q0, F0, kd, cd, F_along)
