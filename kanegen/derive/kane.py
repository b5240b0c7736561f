"""Stage 2 (derive): Kane's equations of motion, in tree form.

With generalized speeds u = dq/dt, Kane's equations read ``F_r + F_r* = 0`` for every free
coordinate r, i.e. ``M(q) du/dt = F(q, u, t)`` with

* ``M_rs = sum_k m_k v_k^r . v_k^s + omega_k^r . I_k . omega_k^s`` (generalized inertia),
* ``F_r = sum_k v_k^r . (R_k - m_k a_k^0)
  + omega_k^r . (T_k - I_k alpha_k^0 - omega_k x I_k omega_k) + joint forces``,

v_k^r, omega_k^r being the partial velocities and partial angular velocities of body k.
Because the model is a tree, v_k^r is the joint column S_r of the body that owns DOF r,
shifted outward to body k; the sums over k therefore collapse body by body along the tree.
This module collects everything symbolic that enters those sums -- the joint-local kinematics
(:mod:`kanegen.derive.kinematics`), the mass properties, the applied loads and the joint
forces, each force sorted by kind -- into :class:`KaneEquations`; the generated kernel performs
the sums numerically (``templates/kg_tree.h``). Nothing here expands the global mass matrix,
which is what keeps a 78-DOF tree at seconds instead of hours.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..model.description import FORCE_POSITION, FORCE_RATE, ModelDescription
from .kinematics import coordinate_symbols, model_kinematics
from .topology import Topology, build_topology

# Generalized-force kinds, in the order of the rows of ``forcing_terms``.
FORCE_KINDS = ("gravity", "velocity", "centrifugal", "coriolis", "euler", "base_motion", "applied",
               "spring", "damper", "friction", "cubic_spring", "quadratic_damper", "gap",
               "bilinear_spring", "generalized")
FORCE_KIND_DOC = {
    "gravity": "weight of every body (effect: gravity)",
    "velocity": "velocity products of the coordinates' own rates (quadratic in u: the "
                "centrifugal, Coriolis and gyroscopic terms of the model's own motion)",
    "centrifugal": "terms quadratic in the prescribed rotation rates (frame rotation; effect: "
                   "centrifugal)",
    "coriolis": "cross terms between the coordinates' rates and the prescribed rates (effect: "
                "coriolis)",
    "euler": "inertia forces of the prescribed accelerations (spin-up)",
    "base_motion": "inertia forces of the prescribed ground acceleration",
    "applied": "applied forces and torques (the model's loads)",
    "spring": "linear joint springs -k (q - rest)",
    "damper": "joint dampers -c u (effect: viscous_damping)",
    "friction": "smoothed Coulomb friction -F tanh(u / v_s) (effect: coulomb_friction)",
    "cubic_spring": "cubic joint springs -k3 (q - rest)^3 (effect: cubic_stiffness)",
    "quadratic_damper": "quadratic joint dampers -c2 |u| u (effect: quadratic_damping)",
    "gap": "backlash: +k clip(q - rest, -g/2, g/2), with the linear spring -k deadzone(q - "
           "rest, g/2) (effect: backlash)",
    "bilinear_spring": "extra stiffness on one side -dk min(q - rest, 0) (effect: "
                       "bilinear_stiffness)",
    "generalized": "the model's [[generalized_force]] expressions of each coordinate's q and u "
                   "(summed per coordinate; always active)",
}
# the joint forces' rows (joint_forces in the kernels), in FORCE_KINDS' order
JOINT_FORCE_KINDS = FORCE_KINDS[FORCE_KINDS.index("spring"):]


@dataclass
class BodyInertia:
    mass: sp.Expr
    h: list          # mass * mass centre, body axes (kg m)
    Io: list         # inertia about the body origin, body axes, row-major (kg m^2)


@dataclass
class KaneEquations:
    model: ModelDescription
    topology: Topology
    joints: list                  # JointKinematics per body
    inertia: list                 # BodyInertia per body
    joint_forces: dict            # kind -> list of expressions, one per free coordinate
    kinds: tuple                  # force kinds present in this model
    coordinates: list = field(default_factory=list)
    parameters: list = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.coordinates)


def body_inertia(body) -> BodyInertia:
    """Mass, first moment and inertia about the body origin (parallel-axis theorem)."""
    m = body.mass
    c = sp.Matrix(body.mass_centre)
    Ic = sp.Matrix(body.inertia)
    Io = Ic + m * ((c.T * c)[0] * sp.eye(3) - c * c.T)
    return BodyInertia(m, [sp.expand(m * ci) for ci in c], [sp.expand(e) for e in Io])


def joint_laws(d, q, u, effects) -> dict:
    """The joint forces of one coordinate (N or N m) by row of JOINT_FORCE_KINDS, q and u its
    coordinate and rate, each law zero unless its effect is in ``effects``. The backlash is a
    row of its own that gives back the spring's force inside the gap, +k clip(q - rest, -g/2,
    g/2): spring and gap together are -k deadzone(q - rest, g/2), and with g = 0 the model is
    exactly the one without it (the spring row untouched)."""
    x = q - d.rest
    zero = sp.Integer(0)
    half = d.gap / 2
    return {
        "spring": -d.stiffness * x,
        "damper": -d.damping * u if "viscous_damping" in effects else zero,
        "friction": (-d.friction * sp.tanh(u / d.friction_velocity)
                     if "coulomb_friction" in effects else zero),
        "cubic_spring": -d.cubic_stiffness * x ** 3 if "cubic_stiffness" in effects else zero,
        "quadratic_damper": (-d.quadratic_damping * sp.Abs(u) * u
                             if "quadratic_damping" in effects else zero),
        "gap": (d.stiffness * sp.Min(sp.Max(x, -half), half)
                if "backlash" in effects and d.gap != 0 else zero),
        "bilinear_spring": (-d.bilinear_stiffness * sp.Min(x, 0)
                            if "bilinear_stiffness" in effects else zero),
    }


def generalized_forces(model: ModelDescription, coordinate: str, q, u) -> sp.Expr:
    """The sum of the model's generalized forces on ``coordinate`` (N or N m), their q and u
    replaced by ``q`` and ``u`` (that coordinate's symbols); 0 when none acts on it."""
    return sp.Add(*[gf.expression.xreplace({FORCE_POSITION: q, FORCE_RATE: u})
                    for gf in model.generalized_forces if gf.coordinate == coordinate])


def derive(model: ModelDescription) -> KaneEquations:
    """Kane's equations of a validated model (bodies in parent-first order). A model of
    elastic rods has explicit equations instead (:func:`kanegen.derive.elastic.derive_rods`)."""
    from .elastic import derive_rods, is_rod_model
    if is_rod_model(model):
        return derive_rods(model)
    topo = build_topology(model)
    joints = model_kinematics(model)
    inertia = [body_inertia(b) for b in model.bodies]
    effects = set(model.effects)
    free = [d for b in model.bodies for d in b.dofs if d.prescribed is None]
    forces = {k: [] for k in JOINT_FORCE_KINDS}
    for d in free:
        q, u, _ = coordinate_symbols(d.name)
        for kind, expr in joint_laws(d, q, u, effects).items():
            forces[kind].append(expr)
        forces["generalized"].append(generalized_forces(model, d.name, q, u))
    kinds = ["velocity"]
    if any(d.prescribed is not None for b in model.bodies for d in b.dofs):
        kinds.append("euler")
        kinds += [e for e in ("centrifugal", "coriolis") if e in effects]
    if "gravity" in effects and any(g != 0 for g in model.gravity):
        kinds.append("gravity")
    if model.ground_motion is not None:
        kinds.append("base_motion")
    if model.loads:
        kinds.append("applied")
    for k, exprs in forces.items():
        if any(e != 0 for e in exprs):
            kinds.append(k)
    kinds = tuple(k for k in FORCE_KINDS if k in kinds)
    return KaneEquations(model, topo, joints, inertia, forces, kinds,
                         coordinates=[d.name for d in free], parameters=list(model.parameters))
