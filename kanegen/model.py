"""Stage 1 of the pipeline: the model description.

A model is a tree of rigid bodies. Each body names its parent (or ``ground``) and its joint;
a joint is an ordered list of primitive motions (translation along or rotation about an axis
of the frame produced by the previous primitive), which covers revolute, prismatic,
three body-fixed rotations, planar, free six-DOF and explicit DOF lists. Every number in a
model may be a parameter expression (``"-l1/2"``); parameters carry defaults.

The same description comes from a TOML file (:func:`read_model`) or from the Python API
(:class:`Model`). Units are SI throughout: m, kg, kg m^2, s, rad, N, N m.
"""
from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from .errors import ModelError, did_you_mean
from .expressions import (
    MAX_MAGNITUDE,
    ExpressionError,
    UnknownName,
    _show,
    name_problem,
    numeric_value,
    parse_expression,
    text_problem,
    unit_problem,
)

GROUND = "ground"
AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
EFFECTS = ("large_motion", "gravity", "centrifugal", "coriolis", "viscous_damping",
           "coulomb_friction", "cubic_stiffness")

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
    friction_velocity (smoothing speed of tanh) in m/s or rad/s.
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
    shape: mode family (see :mod:`kanegen.elastic`); base: 'attached' (u(0) = 0 relative to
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


# ----------------------------------------------------------------------------------------
# Parsing helpers shared by the TOML reader and the Python API
# ----------------------------------------------------------------------------------------
class _Ctx:
    """Where we are while reading, for error messages."""

    def __init__(self, source: str, parameters: dict):
        self.source = source
        self.symbols = {n: sp.Symbol(n, real=True) for n in parameters}
        self.values = {self.symbols[n]: sp.Float(float(v)) for n, v in parameters.items()}
        self.body = None

    def error(self, message, key=None):
        return ModelError(message, self.source, self.body, key)

    def expr(self, value, key) -> sp.Expr:
        """A number or a parameter expression (read by :mod:`kanegen.expressions`, which
        executes nothing), checked for unknown names and for a finite, real value with the
        parameter defaults."""
        if isinstance(value, bool):
            raise self.error(f"expected a number or a parameter expression, got {value!r}", key)
        if isinstance(value, (int, float)):
            if not math.isfinite(value) or abs(value) > MAX_MAGNITUDE:
                raise self.error(f"expected a finite number (|value| <= {MAX_MAGNITUDE:g}), "
                                 f"got {value!r}", key)
            return sp.Integer(value) if isinstance(value, int) else sp.Float(value)
        if isinstance(value, sp.Basic):
            expr = value
            unknown = sorted(str(s) for s in expr.free_symbols if str(s) not in self.symbols)
            if unknown:
                raise self.error(f"unknown parameter '{unknown[0]}'"
                                 f"{did_you_mean(unknown[0], self.symbols)}; declare it under "
                                 "[parameters]", key)
            expr = expr.subs({s: self.symbols[str(s)] for s in expr.free_symbols})
        elif isinstance(value, str):
            try:
                expr = parse_expression(value, self.symbols)
            except UnknownName as exc:
                raise self.error(f"{exc.args[0]}{did_you_mean(exc.name, self.symbols)}; "
                                 "declare it under [parameters]", key) from None
            except ExpressionError as exc:
                raise self.error(f"cannot read expression {_show(value)}: {exc.args[0]}",
                                 key) from None
        else:
            raise self.error(f"expected a number or a parameter expression, got "
                             f"{type(value).__name__} {_show(str(value))}", key)
        if not isinstance(expr, sp.Expr):
            raise self.error("expected a number or a parameter expression, got "
                             f"{_show(str(value))}", key)
        try:
            v = numeric_value(expr, self.values)
        except ExpressionError as exc:
            raise self.error(f"{_show(str(value))} {exc.args[0]}", key) from None
        if abs(v.imag) > 1e-12 * max(1.0, abs(v.real)):
            raise self.error(f"{_show(str(value))} is complex ({v:g}) with the parameter "
                             "defaults; expected a real number", key)
        if abs(v.real) > MAX_MAGNITUDE:
            raise self.error(f"{_show(str(value))} = {v.real:g} is out of range "
                             f"(|value| <= {MAX_MAGNITUDE:g})", key)
        return expr

    def vector(self, value, key, n=3) -> tuple:
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise self.error(f"expected a list of {n} numbers or expressions, got {value!r}", key)
        return tuple(self.expr(v, f"{key}[{i}]") for i, v in enumerate(value))

    def axis(self, value, key) -> tuple:
        if isinstance(value, str):
            name = value.lower().lstrip("+")
            sign = -1 if name.startswith("-") else 1
            name = name.lstrip("-")
            if name not in AXES:
                raise self.error(f"expected an axis 'x', 'y', 'z' or a 3-vector, got {value!r}",
                                 key)
            return tuple(sp.Integer(sign * c) for c in AXES[name])
        if not isinstance(value, (list, tuple)) or len(value) != 3 or not all(
                isinstance(c, (int, float)) and not isinstance(c, bool) for c in value):
            raise self.error(f"expected an axis 'x', 'y', 'z' or a list of 3 numbers, got "
                             f"{value!r}", key)
        vec = [sp.nsimplify(c) if isinstance(c, int) else sp.Float(c) for c in value]
        norm = sp.sqrt(sum(c ** 2 for c in vec))
        if norm == 0:
            raise self.error("axis must not be the zero vector", key)
        return tuple(c / norm for c in vec)

    def law(self, value, key) -> Law:
        if not isinstance(value, dict):
            raise self.error("expected a time law table such as {type = \"harmonic\", "
                             "amplitude = 1.0, frequency = 2.0}", key)
        kind = value.get("type")
        if not isinstance(kind, str) or kind not in LAW_KINDS:
            raise self.error(f"unknown law type {kind!r}{did_you_mean(str(kind), LAW_KINDS)}; "
                             f"expected one of {', '.join(LAW_KINDS)}", f"{key}.type")
        spec = LAW_KINDS[kind]
        if kind == "table":
            _check_keys(self, value, {"type", "t", "value"}, key)
            t, v = value.get("t"), value.get("value")
            if not isinstance(t, list) or not isinstance(v, list) or len(t) != len(v) or len(t) < 2:
                raise self.error("a table law needs lists 't' and 'value' of equal length >= 2",
                                 key)
            if len(t) > MAX_TABLE_SAMPLES:
                raise self.error(f"a table law holds at most {MAX_TABLE_SAMPLES} samples, got "
                                 f"{len(t)}; give long records as a measurement file", key)
            for part, seq in (("t", t), ("value", v)):
                for i, x in enumerate(seq):
                    if isinstance(x, bool) or not isinstance(x, (int, float)) \
                            or not math.isfinite(x) or abs(x) > MAX_MAGNITUDE:
                        raise self.error(f"table samples must be finite numbers, got {x!r}",
                                         f"{key}.{part}[{i}]")
            tt = tuple(float(x) for x in t)
            vv = tuple(float(x) for x in v)
            if any(b <= a for a, b in zip(tt, tt[1:], strict=False)):
                raise self.error("table 't' must be strictly increasing", f"{key}.t")
            return Law("table", {}, tt, vv)
        _check_keys(self, value, set(spec) | {"type"}, key)
        args = {}
        for name, default in spec.items():
            if name in value:
                args[name] = self.expr(value[name], f"{key}.{name}")
            elif default is None:
                raise self.error(f"law '{kind}' needs '{name}'", key)
            else:
                args[name] = sp.Integer(default)
        for name, rule in LAW_RANGES.get(kind, {}).items():
            v = numeric_value(args[name], self.values).real
            if not rule[0](v):
                raise self.error(f"law '{kind}': '{name}' must be {rule[1]}, got {v:g} with the "
                                 "parameter defaults", f"{key}.{name}")
        return Law(kind, args)


def _tables(ctx: _Ctx, data: dict, key: str) -> list:
    """``data[key]`` as a list of tables ([[key]] in the file)."""
    items = data.get(key, [])
    if not isinstance(items, list) or not all(isinstance(t, dict) for t in items):
        raise ctx.error(f"'{key}' must be a list of tables ([[{key}]] sections)", key)
    return items


def _check_keys(ctx: _Ctx, table: dict, allowed, key=None):
    for k in table:
        if k not in allowed:
            where = f"{key}.{k}" if key else k
            raise ctx.error(f"unknown key{did_you_mean(k, allowed)}; expected one of "
                            f"{', '.join(sorted(allowed))}", where)


def _primitives(ctx: _Ctx, spec: dict) -> list:
    """Joint spec -> list of (kind, axis vector, default suffix), with no primitive that
    repeats an earlier one (a singular mass matrix)."""
    prims = _primitive_list(ctx, spec)
    for j, (kind, axis, _) in enumerate(prims):
        for i in range(j - 1, -1, -1):
            k_i, a_i, _ = prims[i]
            if k_i == kind and (a_i == axis or a_i == tuple(-c for c in axis)):
                what = "translation along" if kind == "t" else "rotation about"
                raise ctx.error(f"the joint repeats the {what} the same axis (primitives "
                                f"{i + 1} and {j + 1}): the two coordinates would move the body "
                                "the same way (singular mass matrix)", "dofs")
            if k_i == "r" and a_i != axis:
                break   # a rotation about another axis turns the axis: no repeat beyond it
    return prims


def _primitive_list(ctx: _Ctx, spec: dict) -> list:
    jtype = spec.get("joint", "fixed")
    if not isinstance(jtype, str) or jtype not in JOINT_TYPES:
        raise ctx.error(f"unknown joint type {jtype!r}{did_you_mean(str(jtype), JOINT_TYPES)}; "
                        f"expected one of {', '.join(JOINT_TYPES)}", "joint")

    def named(kind, ax):
        return (kind, ctx.axis(ax, "axis"), f"{kind}{ax}" if isinstance(ax, str) else kind)

    if jtype == "revolute":
        return [named("r", spec.get("axis", "z"))]
    if jtype == "prismatic":
        return [named("t", spec.get("axis", "x"))]
    if jtype in ("rotations", "free"):
        seq = str(spec.get("sequence", "xyz")).lower().translate(str.maketrans("123", "xyz"))
        if len(seq) != 3 or any(c not in AXES for c in seq) or seq[0] == seq[1] or seq[1] == seq[2]:
            raise ctx.error(f"rotation sequence must be three axes with no two consecutive equal "
                            f"(e.g. 'xyz', '123', 'zxz'), got {spec.get('sequence')!r}", "sequence")
        rots = [named("r", c) for c in seq]
        if jtype == "rotations":
            return rots
        return [named("t", "x"), named("t", "y"), named("t", "z")] + rots
    if jtype == "planar":
        normal = str(spec.get("normal", "z")).lower()
        if normal not in AXES:
            raise ctx.error(f"planar normal must be 'x', 'y' or 'z', got {normal!r}", "normal")
        inplane = [a for a in "xyz" if a != normal]
        return [named("t", inplane[0]), named("t", inplane[1]), named("r", normal)]
    if jtype == "dofs":
        lst = spec.get("dofs")
        if not isinstance(lst, list) or not lst:
            raise ctx.error("joint 'dofs' needs a list such as dofs = [\"tz\", \"ry\"]", "dofs")
        out = []
        for item in lst:
            if not (isinstance(item, str) and len(item) == 2 and item[0] in "tr"
                    and item[1] in AXES):
                raise ctx.error(f"each DOF is 't' or 'r' followed by x, y or z, got {item!r}",
                                "dofs")
            out.append(named(item[0], item[1]))
        return out
    return []  # fixed


BODY_KEYS = {"name", "parent", "joint", "axis", "sequence", "normal", "dofs", "coordinates",
             "location", "orientation", "mass", "mass_centre", "inertia", "dof",
             "description"}
DOF_KEYS = {"stiffness", "damping", "rest", "cubic_stiffness", "friction", "friction_velocity",
            "prescribed"}


def _read_name(ctx: _Ctx, spec, index: int, what: str, keys) -> str:
    """The name of a [[body]] or [[rod]] table (set as the error context), keys checked."""
    if not isinstance(spec, dict):
        raise ctx.error(f"{what} #{index + 1} must be a table", what)
    name = spec.get("name")
    ctx.body = name if name_problem(name) is None else f"{what} #{index + 1}"
    if name is None:
        raise ctx.error(f"every {what} needs a name (letters, digits and '_')", "name")
    _check_name(ctx, name, what, "name")
    _check_keys(ctx, spec, keys)
    if "description" in spec:
        problem = text_problem(spec["description"], "description")
        if problem:
            raise ctx.error(problem, "description")
    return name


def _check_name(ctx: _Ctx, name, what: str, key: str) -> str:
    """``name`` checked by :func:`kanegen.expressions.name_problem` (one ModelError)."""
    problem = name_problem(name)
    if problem:
        raise ctx.error(f"{what} name: {problem}", key)
    return name


def _read_body(ctx: _Ctx, spec: dict, index: int) -> Body:
    name = _read_name(ctx, spec, index, "body", BODY_KEYS)
    parent = spec.get("parent")
    if not isinstance(parent, str):
        raise ctx.error(f"expected the parent body's name or '{GROUND}'", "parent")
    prims = _primitives(ctx, spec)
    coords = spec.get("coordinates")
    if coords is None:
        coords = [f"{name}_{suffix}" for _, _, suffix in prims]
        if len(set(coords)) != len(coords):
            coords = [f"{name}_q{i + 1}" for i in range(len(prims))]
    if not isinstance(coords, list) or len(coords) != len(prims):
        raise ctx.error(f"'coordinates' must list {len(prims)} names for a "
                        f"{spec.get('joint', 'fixed')} joint", "coordinates")
    for c in coords:
        _check_name(ctx, c, "coordinate", "coordinates")
    dof_specs = spec.get("dof", {})
    if not isinstance(dof_specs, dict):
        raise ctx.error("'dof' must be a table of coordinate name -> settings", "dof")
    for k in dof_specs:
        if k not in coords:
            raise ctx.error(f"no coordinate '{k}' on this body{did_you_mean(k, coords)}; "
                            f"its coordinates are {', '.join(coords) or 'none'}", f"dof.{k}")
    dofs = []
    for (kind, axis, _), cname in zip(prims, coords, strict=False):
        d = Dof(cname, kind, axis)
        ds = dof_specs.get(cname, {})
        if not isinstance(ds, dict):
            raise ctx.error("expected a table of settings", f"dof.{cname}")
        _check_keys(ctx, ds, DOF_KEYS, f"dof.{cname}")
        for key in DOF_KEYS - {"prescribed"}:
            if key in ds:
                setattr(d, key, ctx.expr(ds[key], f"dof.{cname}.{key}"))
        if "prescribed" in ds:
            d.prescribed = ctx.law(ds["prescribed"], f"dof.{cname}.prescribed")
            if d.prescribed.kind not in ("constant_rate", "spin_up", "harmonic", "constant"):
                raise ctx.error("a prescribed coordinate needs a position law: constant, harmonic, "
                                "constant_rate or spin_up", f"dof.{cname}.prescribed")
        dofs.append(d)
    location = ctx.vector(spec.get("location", [0, 0, 0]), "location")
    if "mass" not in spec:
        raise ctx.error("missing 'mass' (kg); a massless body is written mass = 0", "mass")
    mass = ctx.expr(spec["mass"], "mass")
    if mass.is_number and float(mass) < 0:
        raise ctx.error(f"mass must be >= 0 kg, got {float(mass)}", "mass")
    mass_centre = ctx.vector(spec.get("mass_centre", [0, 0, 0]), "mass_centre")
    inertia = _read_inertia(ctx, spec.get("inertia", [0, 0, 0]))
    orientation = ctx.vector(spec.get("orientation", [0, 0, 0]), "orientation")
    return Body(name, parent, spec.get("joint", "fixed"), dofs, location, mass, mass_centre,
                inertia, orientation)


ROD_KEYS = {"name", "parent", "length", "density", "area", "young", "damping", "modes", "fields",
            "shape", "base", "rotation", "location", "offset", "transverse_stiffness",
            "description"}


def _read_rod(ctx: _Ctx, spec: dict, index: int) -> Body:
    """A ``[[rod]]`` table -> a Body carrying its :class:`Rod` (prescribed rotation about z +
    modal coordinates ``<name>_u1..`` and, in plane, ``<name>_v1..``)."""
    name = _read_name(ctx, spec, index, "rod", ROD_KEYS)
    parent = spec.get("parent", GROUND)
    if not isinstance(parent, str):
        raise ctx.error(f"expected the parent rod's name or '{GROUND}'", "parent")
    vals = {}
    for key in ("length", "density", "area", "young"):
        if key not in spec:
            raise ctx.error(f"missing '{key}' ({ROD_UNITS[key]})", key)
        vals[key] = ctx.expr(spec[key], key)
    vals["damping"] = ctx.expr(spec.get("damping", 0), "damping")
    vals["offset"] = ctx.expr(spec.get("offset", 0), "offset")
    vals["transverse_stiffness"] = ctx.expr(spec.get("transverse_stiffness",
                                                     vals["young"] * vals["area"]),
                                            "transverse_stiffness")
    num = ctx.values
    for key in ("length", "density", "area", "young"):
        v = vals[key].subs(num)
        if not v.is_number or float(v) <= 0:
            raise ctx.error(f"'{key}' must be > 0 ({ROD_UNITS[key]}), got {v}", key)
    for key in ("damping", "offset"):
        v = vals[key].subs(num)
        if not v.is_number or float(v) < 0:
            raise ctx.error(f"'{key}' must be >= 0 ({ROD_UNITS[key]}), got {v}", key)
    modes = spec.get("modes", 4)
    if isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes <= 60:
        raise ctx.error(f"'modes' (assumed modes per field) must be an integer 1..60, got "
                        f"{modes!r}", "modes")
    fields = spec.get("fields", "axial")
    if fields not in ROD_FIELDS:
        raise ctx.error(f"'fields' must be one of {', '.join(ROD_FIELDS)}, got {fields!r}"
                        f"{did_you_mean(str(fields), ROD_FIELDS)}", "fields")
    shape = spec.get("shape", "seed")
    if shape not in ROD_SHAPES:
        raise ctx.error(f"'shape' must be one of {', '.join(ROD_SHAPES)}, got {shape!r}"
                        f"{did_you_mean(str(shape), ROD_SHAPES)}", "shape")
    if shape == "polynomial" and modes > 10:
        raise ctx.error("the polynomial family xi^i is ill-conditioned beyond 10 modes (its "
                        "mass matrix is a Hilbert matrix); use at most 10, or shape = \"sine\" "
                        "/ \"cosine\" for more", "modes")
    base = spec.get("base", "attached")
    if base not in ("attached", "free"):
        raise ctx.error(f"'base' must be 'attached' or 'free', got {base!r}", "base")
    if base == "free" and parent != GROUND:
        raise ctx.error("only a rod on the ground can have a free base (a rod on a rod is "
                        "attached to its tip)", "base")
    if base == "free" and shape == "sine":
        raise ctx.error("the sine family vanishes at x = 0, so it cannot describe a free base; "
                        "use shape = \"cosine\" or \"polynomial\"", "shape")
    if "location" in spec and parent != GROUND:
        raise ctx.error("a rod on a rod turns about the parent's tip; 'location' is only for "
                        "a rod on the ground", "location")
    location = ctx.vector(spec.get("location", [0, 0, 0]), "location")
    rotation = spec.get("rotation", {"type": "constant", "value": 0})
    law = ctx.law(rotation, "rotation")
    if law.kind not in ("constant_rate", "spin_up", "harmonic", "constant"):
        raise ctx.error("a rod's rotation needs a position law: constant, harmonic, "
                        "constant_rate or spin_up", "rotation")
    dofs = [Dof(f"{name}_angle", "r", (0, 0, 1), prescribed=law)]
    dofs += [Dof(f"{name}_u{i + 1}", "u", (1, 0, 0)) for i in range(modes)]
    if fields == "in_plane":
        dofs += [Dof(f"{name}_v{i + 1}", "v", (0, 1, 0)) for i in range(modes)]
    rod = Rod(vals["length"], vals["density"], vals["area"], vals["young"], vals["damping"],
              modes, fields, shape, base, vals["offset"], vals["transverse_stiffness"])
    mass = rod.mass_per_length * rod.length
    ir = mass * rod.length ** 2 / 12
    z = sp.Integer(0)
    inertia = ((z, z, z), (z, ir, z), (z, z, ir))
    return Body(name, parent, "rod", dofs, location, mass, (rod.offset + rod.length / 2, z, z),
                inertia, (0, 0, 0), rod)


ROD_UNITS = {"length": "m", "density": "kg/m^3", "area": "m^2", "young": "N/m^2",
             "damping": "1/s", "offset": "m"}


def _read_inertia(ctx: _Ctx, value) -> tuple:
    z = sp.Integer(0)
    if isinstance(value, (list, tuple)) and len(value) == 3 and not any(
            isinstance(v, (list, tuple)) for v in value):
        d = ctx.vector(value, "inertia")
        rows = ((d[0], z, z), (z, d[1], z), (z, z, d[2]))
    elif isinstance(value, (list, tuple)) and len(value) == 3:
        rows = tuple(ctx.vector(r, f"inertia[{i}]") for i, r in enumerate(value))
        for i in range(3):
            for j in range(i):
                if sp.simplify(rows[i][j] - rows[j][i]) != 0:
                    raise ctx.error("full inertia matrix must be symmetric", "inertia")
    else:
        raise ctx.error("expected principal moments [Ixx, Iyy, Izz] or a 3x3 matrix (kg m^2, "
                        "about the mass centre, body axes)", "inertia")
    return rows


def check_inertia(ctx_source: str, body: Body, values: dict):
    """Physical checks on numeric mass properties (positive mass, triangle inequality)."""
    num = {sp.Symbol(k, real=True): v for k, v in values.items()}
    m = float(body.mass.subs(num))
    if m < 0:
        raise ModelError(f"mass must be >= 0 kg, got {m}", ctx_source, body.name, "mass")
    import numpy as np
    inertia = np.array([[float(e.subs(num)) for e in row] for row in body.inertia])
    ev = np.linalg.eigvalsh(inertia)
    tol = 1e-12 * max(1.0, abs(ev).max())
    if ev.min() < -tol:
        raise ModelError(f"inertia has a negative principal moment ({ev.min():g} kg m^2)",
                         ctx_source, body.name, "inertia")
    a, b, c = ev
    if a + b < c - tol or a + c < b - tol or b + c < a - tol:
        raise ModelError(f"principal moments {a:g}, {b:g}, {c:g} kg m^2 break the triangle "
                         "inequality (no rigid body has them)", ctx_source, body.name, "inertia")


TOP_KEYS = {"name", "description", "parameters", "gravity", "body", "rod", "load", "output",
            "ground_motion", "effects"}


def model_from_dict(data: dict, source: str = "<python>",
                    source_hash: str = "") -> ModelDescription:
    """Build and validate a :class:`ModelDescription` from the TOML structure."""
    pctx = _Ctx(source, {})
    _check_keys(pctx, data, TOP_KEYS)
    name = data.get("name")
    if name is None:
        raise pctx.error("the model needs a name (letters, digits and '_')", "name")
    _check_name(pctx, name, "model", "name")
    description = data.get("description", "")
    problem = text_problem(description, "description")
    if problem:
        raise pctx.error(problem, "description")
    params, units = {}, {}
    raw = data.get("parameters", {})
    if not isinstance(raw, dict):
        raise pctx.error("[parameters] must be a table of name = value", "parameters")
    for pname, pval in raw.items():
        problem = name_problem(pname, parameter=True)
        if problem:
            raise pctx.error(f"parameter name: {problem}", f"parameters.{_show(pname)[1:-1]}")
        if isinstance(pval, dict):
            _check_keys(pctx, pval, {"value", "unit", "doc"}, f"parameters.{pname}")
            unit = pval.get("unit", "")
            problem = unit_problem(unit) or text_problem(pval.get("doc", ""), "doc")
            if problem:
                field_name = "unit" if unit_problem(unit) else "doc"
                raise pctx.error(problem, f"parameters.{pname}.{field_name}")
            units[pname] = unit
            pval = pval.get("value")
        if isinstance(pval, bool) or not isinstance(pval, (int, float)) or not math.isfinite(pval) \
                or abs(pval) > MAX_MAGNITUDE:
            raise pctx.error(f"parameter default must be a finite number (|value| <= "
                             f"{MAX_MAGNITUDE:g}), got {_show(str(pval))}", f"parameters.{pname}")
        params[pname] = float(pval)
    ctx = _Ctx(source, params)
    model = ModelDescription(name=name, description=description,
                             parameters=params, units=units, source=source,
                             source_hash=source_hash)
    model.gravity = ctx.vector(data.get("gravity", [0, 0, 0]), "gravity")
    bodies, rods = data.get("body", []), data.get("rod", [])
    if not isinstance(bodies, list) or not isinstance(rods, list) or not (bodies or rods):
        raise ctx.error("a model needs at least one [[body]] (rigid) or [[rod]] (elastic)", "body")
    if bodies and rods:
        raise ctx.error("a model has either rigid [[body]] tables or elastic [[rod]] tables; "
                        "rods carrying rigid bodies are not supported yet", "rod")
    model.bodies = ([_read_body(ctx, b, i) for i, b in enumerate(bodies)] +
                    [_read_rod(ctx, r, i) for i, r in enumerate(rods)])
    ctx.body = None
    for i, ld in enumerate(_tables(ctx, data, "load")):
        ctx.body = None
        _check_keys(ctx, ld, {"name", "body", "kind", "point", "direction", "frame", "law"},
                    f"load[{i}]")
        lname = _check_name(ctx, ld.get("name", f"load{i + 1}"), "load", f"load[{i}].name")
        kind = ld.get("kind", "force")
        if kind not in ("force", "torque"):
            raise ctx.error(f"load kind must be 'force' or 'torque', got {kind!r}",
                            f"load[{i}].kind")
        frame = ld.get("frame", "ground")
        if frame not in ("ground", "body"):
            raise ctx.error(f"load frame must be 'ground' or 'body', got {frame!r}",
                            f"load[{i}].frame")
        if "law" not in ld:
            raise ctx.error("a load needs a time law, e.g. law = {type = \"constant\", value = 1}",
                            f"load[{i}].law")
        model.loads.append(Load(lname, str(ld.get("body")), kind,
                                ctx.vector(ld.get("point", [0, 0, 0]), f"load[{i}].point"),
                                ctx.axis(ld.get("direction", "z"), f"load[{i}].direction"),
                                frame, ctx.law(ld["law"], f"load[{i}].law")))
    for i, od in enumerate(_tables(ctx, data, "output")):
        ctx.body = None
        key = f"output[{i}]"
        _check_keys(ctx, od, {"name", "body", "point", "quantity", "axis"}, key)
        oname = _check_name(ctx, od.get("name"), "output", f"{key}.name")
        quantity = od.get("quantity", "acceleration")
        if quantity not in ("displacement", "velocity", "acceleration"):
            raise ctx.error(f"quantity must be displacement, velocity or acceleration, got "
                            f"{quantity!r}", f"{key}.quantity")
        axis = od.get("axis", "z")
        if not isinstance(axis, str) or axis not in AXES:
            raise ctx.error(f"axis must be x, y or z, got {axis!r}", f"{key}.axis")
        point = od.get("point", [0, 0, 0])
        if not (isinstance(point, list) and len(point) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and abs(v) <= MAX_MAGNITUDE for v in point)):
            raise ctx.error("point must be 3 finite numbers (m, body axes)", f"{key}.point")
        model.outputs.append(Output(oname, str(od.get("body")), tuple(float(v) for v in point),
                                    quantity, axis))
    gm = data.get("ground_motion")
    if gm is not None:
        if not isinstance(gm, dict):
            raise ctx.error("[ground_motion] must be a table with 'direction' and an "
                            "'acceleration' or 'displacement' law", "ground_motion")
        _check_keys(ctx, gm, {"direction", "acceleration", "displacement"}, "ground_motion")
        if ("acceleration" in gm) == ("displacement" in gm):
            raise ctx.error("give exactly one of 'acceleration' or 'displacement' (a law)",
                            "ground_motion")
        if "acceleration" in gm:
            law = ctx.law(gm["acceleration"], "ground_motion.acceleration")
        else:
            law = ctx.law(gm["displacement"], "ground_motion.displacement")
            if law.kind != "harmonic":
                raise ctx.error("a displacement law must be harmonic (it is differentiated twice); "
                                "give other motions as 'acceleration'",
                                "ground_motion.displacement")
            w = 2 * sp.pi * law.args["frequency"]
            law = Law("harmonic", {"amplitude": -law.args["amplitude"] * w ** 2,
                                   "frequency": law.args["frequency"],
                                   "phase": law.args["phase"], "offset": sp.Integer(0)})
        model.ground_motion = GroundMotion(ctx.axis(gm.get("direction", "z"),
                                                    "ground_motion.direction"), law)
    effects = data.get("effects")
    if effects is None:
        effects = list(default_effects(model))
    if not isinstance(effects, list):
        raise ctx.error(f"'effects' must be a list drawn from {', '.join(EFFECTS)}", "effects")
    for e in effects:
        if not isinstance(e, str) or e not in EFFECTS:
            raise ctx.error(f"unknown effect {e!r}{did_you_mean(str(e), EFFECTS)}; "
                            f"known effects: {', '.join(EFFECTS)}", "effects")
    model.effects = tuple(e for e in EFFECTS if e in effects)
    validate(model)
    return model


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
    if any(b.elastic is not None and b.elastic.damping != 0 for b in model.bodies):
        eff.append("viscous_damping")
    return tuple(dict.fromkeys(eff))


def validate(model: ModelDescription):
    """Tree checks: unique names, known parents, no cycles; numeric mass properties."""
    src = model.source
    names = [b.name for b in model.bodies]
    seen = set()
    for b in model.bodies:
        if b.name in seen:
            raise ModelError("duplicate body name", src, b.name, "name")
        seen.add(b.name)
    for b in model.bodies:
        if b.parent != GROUND and b.parent not in seen:
            hint = did_you_mean(b.parent, names + [GROUND])
            raise ModelError(f"unknown parent '{b.parent}'{hint}; "
                             f"expected a body name or '{GROUND}'", src, b.name, "parent")
        if b.parent == b.name:
            raise ModelError("a body cannot be its own parent", src, b.name, "parent")
    parent = {b.name: b.parent for b in model.bodies}
    for b in model.bodies:
        path, node = [b.name], b.parent
        while node != GROUND:
            if node in path:
                cycle = " -> ".join(path[path.index(node):] + [node])
                raise ModelError(f"the parents form a cycle ({cycle}); a model must be a tree",
                                 src, b.name, "parent")
            path.append(node)
            node = parent[node]
    _check_namespace(model)
    bodies = set(names)
    for od in model.outputs:
        if od.body not in bodies:
            raise ModelError(f"output '{od.name}' is on unknown body '{od.body}'"
                             f"{did_you_mean(od.body, names)}", src, None, "output.body")
    for ld in model.loads:
        if ld.body not in bodies:
            raise ModelError(f"load '{ld.name}' is on unknown body '{ld.body}'"
                             f"{did_you_mean(ld.body, names)}", src, None, "load.body")
    if not model.coordinates:
        raise ModelError("the model has no free coordinates (all joints fixed or prescribed)", src)
    _validate_rods(model)
    for b in model.bodies:
        check_inertia(src, b, model.parameters)
    # a body with no mass anywhere below it makes the mass matrix singular
    subtree_mass = {n: 0.0 for n in names}
    num = {sp.Symbol(k, real=True): v for k, v in model.parameters.items()}
    masses = {b.name: float(b.mass.subs(num)) for b in model.bodies}
    order = topological_order(model)
    for n in reversed(order):
        subtree_mass[n] += masses[n]
        if parent[n] != GROUND:
            subtree_mass[parent[n]] += subtree_mass[n]
    for b in model.bodies:
        if b.dofs and subtree_mass[b.name] <= 0.0:
            raise ModelError("this body and all bodies it carries have zero mass, so its "
                             "coordinates have no inertia (singular mass matrix)", src, b.name,
                             "mass")


def _check_namespace(model: ModelDescription):
    """One namespace for every name in a model: parameters, bodies (and rods), coordinates
    (prescribed ones included), loads and outputs never share a name, so no name can stand
    for two things in the equations or in the generated code."""
    seen = {}

    def claim(name, what, body, key):
        if name in seen:
            other, other_body = seen[name]
            where = f" of body '{other_body}'" if other_body else ""
            raise ModelError(f"{what} name '{name}' is already used by a {other}{where}; every "
                             "name in a model (parameter, body, coordinate, load, output) must "
                             "be unique", model.source, body, key)
        seen[name] = (what, body)

    for p in model.parameters:
        claim(p, "parameter", None, f"parameters.{p}")
    for b in model.bodies:
        claim(b.name, "rod" if b.elastic is not None else "body", b.name, "name")
    for b in model.bodies:
        for d in b.dofs:
            claim(d.name, "coordinate", b.name, "coordinates")
    for i, ld in enumerate(model.loads):
        claim(ld.name, "load", None, f"load[{i}].name")
    for i, od in enumerate(model.outputs):
        claim(od.name, "output", None, f"output[{i}].name")


def _validate_rods(model: ModelDescription):
    """Loads and outputs on a rod act at a section (x, 0, 0) with 0 <= x <= length; rods live
    in the x-y plane, so a load on a rod is a force with no z component."""
    src = model.source
    rods = {b.name: b for b in model.bodies if b.elastic is not None}
    if not rods:
        return
    num = {sp.Symbol(k, real=True): v for k, v in model.parameters.items()}
    if model.ground_motion is not None:
        raise ModelError("ground motion is not supported for rod models yet", src, None,
                         "ground_motion")
    def section(point, body, what, key):
        length = float(rods[body].elastic.length.subs(num))
        vals = [sp.sympify(c).subs(num) for c in point]
        if not all(v.is_number for v in vals):
            raise ModelError(f"{what}: the section must be numeric", src, body, key)
        x, y, z = (float(v) for v in vals)
        if y != 0 or z != 0 or not -1e-12 <= x <= length * (1 + 1e-12):
            raise ModelError(f"{what}: a point on a rod is a section (x, 0, 0) with 0 <= x <= "
                             f"length = {length:g} m, got {list(point)}", src, body, key)
    for ld in model.loads:
        if ld.body in rods:
            section(ld.point, ld.body, f"load '{ld.name}'", "load.point")
            if ld.kind != "force" or float(sp.sympify(ld.direction[2])) != 0:
                raise ModelError(f"load '{ld.name}': a load on a rod is a force in the x-y plane "
                                 "(direction with no z component)", src, ld.body, "load")
    for od in model.outputs:
        if od.body in rods:
            section(od.point, od.body, f"output '{od.name}'", "output.point")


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


def read_model(path) -> ModelDescription:
    """Read a model TOML file. Raises :class:`ModelError` naming the file on any problem."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"cannot read model file: {exc.strerror}", str(path)) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"not valid TOML: {exc}", str(path)) from None
    model = model_from_dict(data, str(path), hashlib.sha256(raw).hexdigest())
    model.bodies = _reorder(model)
    return model


def _reorder(model: ModelDescription) -> list:
    order = topological_order(model)
    by_name = {b.name: b for b in model.bodies}
    return [by_name[n] for n in order]


class Model:
    """Python API equivalent to a model file.

    >>> m = Model("pendulum", parameters={"m": 1.0, "l": 1.0, "g": 9.81}, gravity=[0, 0, "-g"])
    >>> _ = m.add_body("bob", parent="ground", joint="revolute", axis="y", mass="m",
    ...                mass_centre=[0, 0, "-l"])
    >>> desc = m.describe()
    >>> desc.coordinates
    ['bob_ry']
    """

    def __init__(self, name, parameters=None, gravity=(0, 0, 0), description="", effects=None):
        self._data = {"name": name, "description": description,
                      "parameters": dict(parameters or {}), "gravity": list(gravity),
                      "body": [], "rod": [], "load": []}
        if effects is not None:
            self._data["effects"] = list(effects)

    def add_body(self, name, parent, joint="fixed", **keys):
        """Add a body; keys as in the model file (axis, location, mass, mass_centre, inertia,
        coordinates, dof={coord: {stiffness: ..., damping: ...}})."""
        self._data["body"].append({"name": name, "parent": parent, "joint": joint, **keys})
        return self

    def add_rod(self, name, parent="ground", **keys):
        """Add an elastic rod; keys as in a ``[[rod]]`` table (length, density, area, young,
        damping, modes, fields, shape, base, rotation, location, offset)."""
        self._data["rod"].append({"name": name, "parent": parent, **keys})
        return self

    def add_load(self, name, body, law, kind="force", point=(0, 0, 0), direction="z",
                 frame="ground"):
        self._data["load"].append({"name": name, "body": body, "law": law, "kind": kind,
                                   "point": list(point), "direction": direction, "frame": frame})
        return self

    def set_ground_motion(self, direction="z", acceleration=None, displacement=None):
        gm = {"direction": direction}
        if acceleration is not None:
            gm["acceleration"] = acceleration
        if displacement is not None:
            gm["displacement"] = displacement
        self._data["ground_motion"] = gm
        return self

    def to_dict(self) -> dict:
        out = {k: v for k, v in self._data.items() if v != [] or k == "effects"}
        if not out.get("body") and not out.get("rod"):
            out["body"] = []
        return out

    def describe(self) -> ModelDescription:
        import json
        text = json.dumps(self.to_dict(), sort_keys=True, default=str)
        desc = model_from_dict(self.to_dict(), "<python>",
                               hashlib.sha256(text.encode()).hexdigest())
        desc.bodies = _reorder(desc)
        return desc


def _toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif c == "\n":
            out.append("\\n")
        elif c == "\t":
            out.append("\\t")
        elif ord(c) < 32 or ord(c) == 0x7f:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def to_toml(data: dict) -> str:
    """Serialise a model dictionary (as read from TOML, or :meth:`Model.to_dict`) to TOML text.

    Handles the model file's structure: scalars, lists, inline tables and [[body]]/[[load]]
    arrays of tables with their [body.dof] sub-tables. Key order is kept, so output is stable.
    """
    def scalar(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return _toml_string(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(scalar(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {scalar(x)}" for k, x in v.items()) + " }"
        if isinstance(v, sp.Basic):
            return scalar(float(v)) if v.is_number else scalar(str(v))
        raise TypeError(f"cannot write {v!r} to TOML")

    lines = []
    tables = {}
    for k, v in data.items():
        if isinstance(v, dict) and k in ("parameters", "ground_motion"):
            tables[k] = v
        elif isinstance(v, list) and k in ("body", "rod", "load", "output"):
            tables[k] = v
        else:
            lines.append(f"{k} = {scalar(v)}")
    for k, v in tables.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {scalar(vv)}" for kk, vv in v.items()]
        else:
            for item in v:
                lines += ["", f"[[{k}]]"]
                sub = {}
                for kk, vv in item.items():
                    if kk == "dof" and isinstance(vv, dict):
                        sub[kk] = vv
                    else:
                        lines.append(f"{kk} = {scalar(vv)}")
                for kk, vv in sub.items():
                    if not vv:
                        continue   # an empty table needs no header
                    lines.append(f"[{k}.{kk}]")
                    lines += [f"{c} = {scalar(s)}" for c, s in vv.items()]
    return "\n".join(lines) + "\n"
