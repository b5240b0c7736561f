"""Reading a model: the TOML structure (from a file or the Python API) checked key by key into a
:class:`~kanegen.model.description.ModelDescription`; every problem is one
:class:`~kanegen.errors.ModelError` naming the file, body and key."""
from __future__ import annotations

import hashlib
import math
import tomllib
from pathlib import Path

import sympy as sp

from ..errors import ModelError, did_you_mean
from .checks import validate
from .description import (
    AXES,
    EFFECTS,
    GROUND,
    JOINT_TYPES,
    LAW_KINDS,
    LAW_RANGES,
    MAX_TABLE_SAMPLES,
    ROD_FIELDS,
    ROD_SHAPES,
    Body,
    Dof,
    GroundMotion,
    Law,
    Load,
    ModelDescription,
    Output,
    Rod,
    bodies_parent_first,
    default_effects,
)
from .expressions import (
    MAX_MAGNITUDE,
    ExpressionError,
    UnknownName,
    name_problem,
    numeric_value,
    parse_expression,
    shown_text,
    text_problem,
    unit_problem,
)
from .schema import allowed, section_keys, unit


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
        """A number or a parameter expression (read by :mod:`kanegen.model.expressions`, which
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
                raise self.error(f"cannot read expression {shown_text(value)}: {exc.args[0]}",
                                 key) from None
        else:
            raise self.error(f"expected a number or a parameter expression, got "
                             f"{type(value).__name__} {shown_text(str(value))}", key)
        if not isinstance(expr, sp.Expr):
            raise self.error("expected a number or a parameter expression, got "
                             f"{shown_text(str(value))}", key)
        try:
            v = numeric_value(expr, self.values)
        except ExpressionError as exc:
            raise self.error(f"{shown_text(str(value))} {exc.args[0]}", key) from None
        if abs(v.imag) > 1e-12 * max(1.0, abs(v.real)):
            raise self.error(f"{shown_text(str(value))} is complex ({v:g}) with the parameter "
                             "defaults; expected a real number", key)
        if abs(v.real) > MAX_MAGNITUDE:
            raise self.error(f"{shown_text(str(value))} = {v.real:g} is out of range "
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


def _check_keys(ctx: _Ctx, table: dict, keys, key=None):
    """Every key of ``table`` one of ``keys`` (the schema's for that table)."""
    for k in table:
        if k not in keys:
            where = f"{key}.{k}" if key else k
            raise ctx.error(f"unknown key{did_you_mean(k, keys)}; expected one of "
                            f"{', '.join(sorted(keys))}", where)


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


BODY_KEYS = allowed("body")
DOF_KEYS = allowed("dof")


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
    """``name`` checked by :func:`kanegen.model.expressions.name_problem` (one ModelError)."""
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
    coords = _coordinate_names(ctx, spec, name, prims)
    dof_specs = spec.get("dof", {})
    if not isinstance(dof_specs, dict):
        raise ctx.error("'dof' must be a table of coordinate name -> settings", "dof")
    for k in dof_specs:
        if k not in coords:
            raise ctx.error(f"no coordinate '{k}' on this body{did_you_mean(k, coords)}; "
                            f"its coordinates are {', '.join(coords) or 'none'}", f"dof.{k}")
    dofs = [_read_dof(ctx, Dof(cname, kind, axis), dof_specs.get(cname, {}))
            for (kind, axis, _), cname in zip(prims, coords, strict=False)]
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


def _coordinate_names(ctx: _Ctx, spec: dict, name: str, prims: list) -> list:
    """The joint's coordinate names: given, or ``<body>_<primitive>`` (``<body>_q<i>`` when
    primitives repeat)."""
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
    return coords


def _read_dof(ctx: _Ctx, d: Dof, ds) -> Dof:
    """A coordinate's joint law (``[body.dof] NAME = {...}``) read into ``d``."""
    if not isinstance(ds, dict):
        raise ctx.error("expected a table of settings", f"dof.{d.name}")
    _check_keys(ctx, ds, DOF_KEYS, f"dof.{d.name}")
    for key in DOF_KEYS - {"prescribed"}:
        if key in ds:
            setattr(d, key, ctx.expr(ds[key], f"dof.{d.name}.{key}"))
    if "prescribed" in ds:
        d.prescribed = ctx.law(ds["prescribed"], f"dof.{d.name}.prescribed")
        if d.prescribed.kind not in POSITION_LAWS:
            raise ctx.error("a prescribed coordinate needs a position law: constant, harmonic, "
                            "constant_rate or spin_up", f"dof.{d.name}.prescribed")
    return d


POSITION_LAWS = ("constant_rate", "spin_up", "harmonic", "constant")
ROD_KEYS = allowed("rod")


def _rod_section_values(ctx: _Ctx, spec: dict) -> dict:
    """Length (m), density (kg/m^3), area (m^2), Young's modulus (N/m^2), damping (1/s),
    offset (m) and transverse stiffness (N) of a rod, positive where they must be."""
    vals = {}
    for key in ("length", "density", "area", "young"):
        if key not in spec:
            raise ctx.error(f"missing '{key}' ({unit('rod', key)})", key)
        vals[key] = ctx.expr(spec[key], key)
    vals["damping"] = ctx.expr(spec.get("damping", 0), "damping")
    vals["offset"] = ctx.expr(spec.get("offset", 0), "offset")
    vals["transverse_stiffness"] = ctx.expr(spec.get("transverse_stiffness",
                                                     vals["young"] * vals["area"]),
                                            "transverse_stiffness")
    for key, strict in (("length", True), ("density", True), ("area", True), ("young", True),
                        ("damping", False), ("offset", False)):
        v = vals[key].subs(ctx.values)
        if not v.is_number or (float(v) <= 0 if strict else float(v) < 0):
            raise ctx.error(f"'{key}' must be {'>' if strict else '>='} 0 "
                            f"({unit('rod', key)}), got {v}", key)
    return vals


def _rod_discretisation(ctx: _Ctx, spec: dict, parent: str) -> tuple:
    """(modes, fields, shape, base) of a rod's assumed-mode discretisation, checked together."""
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
    return modes, fields, shape, base


def _read_rod(ctx: _Ctx, spec: dict, index: int) -> Body:
    """A ``[[rod]]`` table -> a Body carrying its :class:`Rod` (prescribed rotation about z +
    modal coordinates ``<name>_u1..`` and, in plane, ``<name>_v1..``)."""
    name = _read_name(ctx, spec, index, "rod", ROD_KEYS)
    parent = spec.get("parent", GROUND)
    if not isinstance(parent, str):
        raise ctx.error(f"expected the parent rod's name or '{GROUND}'", "parent")
    vals = _rod_section_values(ctx, spec)
    modes, fields, shape, base = _rod_discretisation(ctx, spec, parent)
    if "location" in spec and parent != GROUND:
        raise ctx.error("a rod on a rod turns about the parent's tip; 'location' is only for "
                        "a rod on the ground", "location")
    location = ctx.vector(spec.get("location", [0, 0, 0]), "location")
    rotation = spec.get("rotation", {"type": "constant", "value": 0})
    law = ctx.law(rotation, "rotation")
    if law.kind not in POSITION_LAWS:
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




TOP_KEYS = allowed("model")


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
    params, units = _read_parameters(pctx, data.get("parameters", {}))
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
    model.loads = [_read_load(ctx, ld, i) for i, ld in enumerate(_tables(ctx, data, "load"))]
    model.outputs = [_read_output(ctx, od, i)
                     for i, od in enumerate(_tables(ctx, data, "output"))]
    if data.get("ground_motion") is not None:
        model.ground_motion = _read_ground_motion(ctx, data["ground_motion"])
    model.effects = _read_effects(ctx, data.get("effects"), model)
    validate(model)
    return model


def _read_parameters(ctx: _Ctx, raw) -> tuple:
    """``[parameters]`` -> (name -> default, name -> unit text)."""
    params, units = {}, {}
    if not isinstance(raw, dict):
        raise ctx.error("[parameters] must be a table of name = value", "parameters")
    for pname, pval in raw.items():
        problem = name_problem(pname, parameter=True)
        if problem:
            raise ctx.error(f"parameter name: {problem}", f"parameters.{shown_text(pname)[1:-1]}")
        if isinstance(pval, dict):
            _check_keys(ctx, pval, allowed("parameters"), f"parameters.{pname}")
            unit_text = pval.get("unit", "")
            problem = unit_problem(unit_text) or text_problem(pval.get("doc", ""), "doc")
            if problem:
                field_name = "unit" if unit_problem(unit_text) else "doc"
                raise ctx.error(problem, f"parameters.{pname}.{field_name}")
            units[pname] = unit_text
            pval = pval.get("value")
        if isinstance(pval, bool) or not isinstance(pval, (int, float)) or not math.isfinite(pval) \
                or abs(pval) > MAX_MAGNITUDE:
            raise ctx.error(f"parameter default must be a finite number (|value| <= "
                            f"{MAX_MAGNITUDE:g}), got {shown_text(str(pval))}",
                            f"parameters.{pname}")
        params[pname] = float(pval)
    return params, units


def _choice(ctx: _Ctx, table: dict, section: str, key: str, where: str):
    """``table[key]`` (or the schema's default) checked against the schema's choices."""
    spec = section_keys(section)[key]
    value = table.get(key, spec.default)
    if not isinstance(value, str) or value not in spec.choices:
        raise ctx.error(f"{key} must be {' or '.join(map(repr, spec.choices))}, got {value!r}"
                        f"{did_you_mean(str(value), spec.choices)}", where)
    return value


def _read_load(ctx: _Ctx, ld: dict, i: int) -> Load:
    ctx.body = None
    _check_keys(ctx, ld, allowed("load"), f"load[{i}]")
    lname = _check_name(ctx, ld.get("name", f"load{i + 1}"), "load", f"load[{i}].name")
    kind = _choice(ctx, ld, "load", "kind", f"load[{i}].kind")
    frame = _choice(ctx, ld, "load", "frame", f"load[{i}].frame")
    if "law" not in ld:
        raise ctx.error("a load needs a time law, e.g. law = {type = \"constant\", value = 1}",
                        f"load[{i}].law")
    return Load(lname, str(ld.get("body")), kind,
                ctx.vector(ld.get("point", [0, 0, 0]), f"load[{i}].point"),
                ctx.axis(ld.get("direction", "z"), f"load[{i}].direction"),
                frame, ctx.law(ld["law"], f"load[{i}].law"))


def _read_output(ctx: _Ctx, od: dict, i: int) -> Output:
    ctx.body = None
    key = f"output[{i}]"
    _check_keys(ctx, od, allowed("output"), key)
    oname = _check_name(ctx, od.get("name"), "output", f"{key}.name")
    quantity = _choice(ctx, od, "output", "quantity", f"{key}.quantity")
    axis = _choice(ctx, od, "output", "axis", f"{key}.axis")
    point = od.get("point", [0, 0, 0])
    if not (isinstance(point, list) and len(point) == 3 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            and abs(v) <= MAX_MAGNITUDE for v in point)):
        raise ctx.error("point must be 3 finite numbers (m, body axes)", f"{key}.point")
    return Output(oname, str(od.get("body")), tuple(float(v) for v in point), quantity, axis)


def _read_ground_motion(ctx: _Ctx, gm) -> GroundMotion:
    if not isinstance(gm, dict):
        raise ctx.error("[ground_motion] must be a table with 'direction' and an "
                        "'acceleration' or 'displacement' law", "ground_motion")
    _check_keys(ctx, gm, allowed("ground_motion"), "ground_motion")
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
    return GroundMotion(ctx.axis(gm.get("direction", "z"), "ground_motion.direction"), law)


def _read_effects(ctx: _Ctx, effects, model: ModelDescription) -> tuple:
    """``effects`` (default: what the model's data imply) in the canonical order."""
    if effects is None:
        effects = list(default_effects(model))
    if not isinstance(effects, list):
        raise ctx.error(f"'effects' must be a list drawn from {', '.join(EFFECTS)}", "effects")
    for e in effects:
        if not isinstance(e, str) or e not in EFFECTS:
            raise ctx.error(f"unknown effect {e!r}{did_you_mean(str(e), EFFECTS)}; "
                            f"known effects: {', '.join(EFFECTS)}", "effects")
    return tuple(e for e in EFFECTS if e in effects)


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
    model.bodies = bodies_parent_first(model)
    return model
