"""The model description: bodies, joints as primitive lists, joint laws, elastic rods, loads,
outputs and ground motion, as frozen data the derivation reads. Units SI: m, kg, kg m^2, s,
rad, N, N m."""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..errors import ModelError, did_you_mean

GROUND = "ground"
AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
EFFECTS = ("large_motion", "gravity", "centrifugal", "coriolis", "viscous_damping",
           "coulomb_friction", "cubic_stiffness", "quadratic_damping", "backlash",
           "bilinear_stiffness")

# Joint types as primitive lists: (kind, axis-name) with kind 't' translation, 'r' rotation.
JOINT_TYPES = ("revolute", "prismatic", "rotations", "planar", "free", "fixed", "dofs")


@dataclass(frozen=True)
class Law:
    """A time law: ``kind`` in LAW_KINDS with its parameter expressions (SymPy)."""
    kind: str
    args: dict
    table_t: tuple = ()
    table_v: tuple = ()


MAX_TABLE_SAMPLES = 100_000

# Each law kind with its arguments (name -> default or None if required).
LAW_KINDS = {
    "constant": {"value": None},
    "harmonic": {"amplitude": None, "frequency": None, "phase": 0, "offset": 0},
    "pulse": {"amplitude": None, "start": 0, "duration": None},
    "sweep": {"amplitude": None, "f_start": None, "f_end": None, "duration": None, "start": 0},
    "table": {},
    # prescribed motions (position laws): q = initial + rate t; smooth spin-up to rate.
    "constant_rate": {"rate": None, "initial": 0},
    "spin_up": {"rate": None, "duration": None, "initial": 0},
}

# the laws a prescribed coordinate (or a rod's rotation) may follow: positions, not forces
POSITION_LAWS = ("constant_rate", "spin_up", "harmonic", "constant")
# the laws of a load's magnitude and of a ground acceleration: signals over time (a position
# law's ramp or spin-up is a motion, not a force)
SIGNAL_LAWS = ("constant", "harmonic", "pulse", "sweep", "table")

_POSITIVE = (lambda v: v > 0, "> 0")
_NONNEGATIVE = (lambda v: v >= 0, ">= 0")
# value ranges of law arguments, checked with the parameter defaults when a law is read
LAW_RANGES = {
    "harmonic": {"frequency": _NONNEGATIVE},
    "pulse": {"duration": _POSITIVE},
    "sweep": {"f_start": _NONNEGATIVE, "f_end": _NONNEGATIVE, "duration": _POSITIVE},
    "spin_up": {"duration": _POSITIVE},
}


@dataclass
class Dof:
    """One generalized coordinate of a joint, with its diagonal joint spring and damper.

    stiffness in N/m or N m/rad, damping in N s/m or N m s/rad, rest in m or rad,
    cubic_stiffness in N/m^3 or N m/rad^3, friction (Coulomb force level) in N or N m,
    friction_velocity (smoothing speed of tanh) in m/s or rad/s, quadratic_damping (force
    -c2 |u| u) in N s^2/m^2 or N m s^2/rad^2, gap (total width of the backlash centred at rest
    in which the linear spring does not act, >= 0) in m or rad, bilinear_stiffness (extra
    stiffness for q < rest only, any sign) in N/m or N m/rad.
    A DOF with ``prescribed`` set is driven by that position law and is not a coordinate.
    """
    name: str
    kind: str            # 't' or 'r'
    axis: tuple          # unit vector (floats) in the frame before this primitive
    stiffness: sp.Expr = sp.Integer(0)
    damping: sp.Expr = sp.Integer(0)
    rest: sp.Expr = sp.Integer(0)
    cubic_stiffness: sp.Expr = sp.Integer(0)
    friction: sp.Expr = sp.Integer(0)
    friction_velocity: sp.Expr = sp.Float(1e-3)
    quadratic_damping: sp.Expr = sp.Integer(0)
    gap: sp.Expr = sp.Integer(0)
    bilinear_stiffness: sp.Expr = sp.Integer(0)
    prescribed: Law | None = None


@dataclass
class Body:
    """A rigid body: joint to its parent, mass properties in body axes.

    location: joint origin in the parent frame (m); orientation: fixed rotation of the joint
    frame relative to the parent (body-fixed x, y, z angles, rad), applied before the joint's
    own motion (e.g. a thigh pitched forward in a seated posture); mass_centre: body frame (m);
    inertia: 3x3 about the mass centre in body axes (kg m^2).
    """
    name: str
    parent: str
    joint: str
    dofs: list
    location: tuple
    mass: sp.Expr
    mass_centre: tuple
    inertia: tuple       # 3x3 nested tuples of expressions
    orientation: tuple = (0, 0, 0)   # fixed joint-frame rotation in the parent (rad, x-y-z)
    elastic: "Rod | None" = None     # set for an elastic rod (``[[rod]]``), see :class:`Rod`


ROD_SHAPES = ("seed", "sine", "cosine", "polynomial")

# a coordinate's unit by its kind: a translation, a rotation, or a rod's modal amplitude along
# (u) or across (v) the rod, which multiplies a dimensionless shape function: metres
COORDINATE_UNITS = {"t": "m", "r": "rad", "u": "m", "v": "m"}
GENERIC_UNIT = "m or rad"     # a coordinate whose kind is not known


def rate_unit(unit: str, order: int) -> str:
    """The unit of a quantity's ``order``-th time derivative: m -> m/s -> m/s^2."""
    if order == 0:
        return unit
    if unit == GENERIC_UNIT:
        return ["m or rad", "m/s or rad/s", "m/s^2 or rad/s^2"][order]
    return f"{unit}/s" if order == 1 else f"{unit}/s^2"
ROD_FIELDS = ("axial", "in_plane")


@dataclass
class Rod:
    """An elastic rod in the x-y plane (``[[rod]]`` in a model file), Galerkin-discretised.

    The rod's frame turns about z relative to its parent's frame by the prescribed angle of
    its ``<name>_angle`` DOF, about the ground point ``location`` (first rod) or about the
    parent rod's deformed tip. Material section x in [0, length] sits at ``offset + x + u(x)``
    along the rod axis (and ``v(x)`` across it with ``fields = "in_plane"``), with
    u(x) = sum_eta phi_eta(x / length) q_u_eta and v likewise.

    length, offset in m; density in kg/m^3; area in m^2; young in N/m^2; damping beta in 1/s
    (external viscous damping: force per unit length -rho A beta v, v the section's velocity
    relative to the ground, as in the seed's Eqs. 17-22); transverse_stiffness in N (the
    coefficient of v'' in the seed's in-plane model, default young * area).
    shape: mode family (see :mod:`kanegen.derive.elastic`); base: 'attached' (u(0) = 0 relative to
    the base point) or 'free' (a free-free rod whose base is a force-free end; ground only).
    """
    length: sp.Expr
    density: sp.Expr
    area: sp.Expr
    young: sp.Expr
    damping: sp.Expr
    modes: int
    fields: str
    shape: str
    base: str
    offset: sp.Expr
    transverse_stiffness: sp.Expr

    @property
    def mass_per_length(self) -> sp.Expr:
        return self.density * self.area


@dataclass
class Load:
    """A force (N) or torque (N m) on a body: magnitude law times a fixed direction."""
    name: str
    body: str
    kind: str            # 'force' or 'torque'
    point: tuple         # point of application in the body frame (m)
    direction: tuple     # unit vector
    frame: str           # 'ground' or 'body': where direction is fixed
    law: Law


@dataclass
class Output:
    """A named measurable quantity: a body point's displacement/velocity (relative to the base)
    or absolute acceleration along a ground axis, in m, m/s, m/s^2."""
    name: str
    body: str
    point: tuple
    quantity: str        # displacement | velocity | acceleration
    axis: str            # x | y | z


#: the symbols a generalized force's expression uses for its coordinate's position (m or rad)
#: and rate (m/s or rad/s); the derivation puts the coordinate's own q_/u_ symbols in their place
FORCE_POSITION = sp.Symbol("q", real=True)
FORCE_RATE = sp.Symbol("u", real=True)


@dataclass
class GeneralizedForce:
    """A generalized force (``[[generalized_force]]``) acting on one free coordinate only: N for
    a translation, N m for a rotation, an expression of numbers, parameters and the
    coordinate's own position and rate :data:`FORCE_POSITION` (q, m or rad) and
    :data:`FORCE_RATE` (u, m/s or rad/s). Always active (no effect gates it); several on one
    coordinate add. Counted by its work, not as a potential: the model's spring energy leaves
    it out even when it has one (-k3 q^3)."""
    name: str
    coordinate: str
    expression: sp.Expr
    description: str = ""


@dataclass
class GroundMotion:
    """Prescribed translation of the ground (base) frame: acceleration (m/s^2) along direction."""
    direction: tuple
    law: Law             # acceleration law


@dataclass
class ModelDescription:
    name: str
    description: str = ""
    parameters: dict = field(default_factory=dict)     # name -> default float (insertion order)
    units: dict = field(default_factory=dict)          # name -> unit string
    gravity: tuple = (sp.Integer(0), sp.Integer(0), sp.Integer(0))
    bodies: list = field(default_factory=list)
    loads: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    ground_motion: GroundMotion | None = None
    generalized_forces: list = field(default_factory=list)   # GeneralizedForce, file order
    effects: tuple = ()
    source: str = "<python>"
    source_hash: str = ""

    # -- convenience ------------------------------------------------------------------
    @property
    def coordinates(self) -> list:
        """Names of the generalized coordinates, in tree (body) order."""
        return [d.name for b in self.bodies for d in b.dofs if d.prescribed is None]

    @property
    def inputs(self) -> list:
        """Names of the input channels: each load, and the ground acceleration."""
        names = [ld.name for ld in self.loads]
        if self.ground_motion is not None:
            names.append("ground_acceleration")
        return names

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        known = [b.name for b in self.bodies]
        raise ModelError(f"no body named '{name}'{did_you_mean(name, known)}", self.source)

    def symbols(self) -> dict:
        return {n: sp.Symbol(n, real=True) for n in self.parameters}


def default_effects(model: ModelDescription) -> tuple:
    """Effects a model has when its file does not list them: what its data imply."""
    eff = ["large_motion"]
    if any(g != 0 for g in model.gravity):
        eff.append("gravity")
    dofs = [d for b in model.bodies for d in b.dofs]
    if any(d.prescribed is not None for d in dofs):
        eff += ["centrifugal", "coriolis"]   # a prescribed motion makes a moving frame
    if any(d.damping != 0 for d in dofs):
        eff.append("viscous_damping")
    if any(d.friction != 0 for d in dofs):
        eff.append("coulomb_friction")
    if any(d.cubic_stiffness != 0 for d in dofs):
        eff.append("cubic_stiffness")
    if any(d.quadratic_damping != 0 for d in dofs):
        eff.append("quadratic_damping")
    if any(d.gap != 0 for d in dofs):
        eff.append("backlash")
    if any(d.bilinear_stiffness != 0 for d in dofs):
        eff.append("bilinear_stiffness")
    if any(b.elastic is not None and b.elastic.damping != 0 for b in model.bodies):
        eff.append("viscous_damping")
    return tuple(dict.fromkeys(eff))


def topological_order(model: ModelDescription) -> list:
    """Body names with every parent before its children, keeping the file's order wherever
    it already is parent-first (so body numbers match the user's numbering)."""
    placed, order = {GROUND}, []
    pending = [b for b in model.bodies]
    while pending:
        for i, b in enumerate(pending):
            if b.parent in placed:
                order.append(b.name)
                placed.add(b.name)
                del pending[i]
                break
        else:  # validate() rejects cycles and unknown parents before we get here
            raise ModelError("bodies do not form a tree", model.source)
    return order


def bodies_parent_first(model: ModelDescription) -> list:
    order = topological_order(model)
    by_name = {b.name: b for b in model.bodies}
    return [by_name[n] for n in order]
