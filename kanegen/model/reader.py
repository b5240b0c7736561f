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
from .context import ReadContext, check_keys, check_name, checked_choice, read_table_name, tables_of
from .description import (
    AXES,
    EFFECTS,
    FORCE_POSITION,
    FORCE_RATE,
    GROUND,
    JOINT_TYPES,
    Body,
    Dof,
    GeneralizedForce,
    GroundMotion,
    Law,
    Load,
    ModelDescription,
    Output,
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
from .rod_reader import read_rod
from .schema import allowed, section_keys


def _primitives(ctx: ReadContext, spec: dict) -> list:
    """Joint spec -> list of (kind, axis vector, default suffix), with no primitive that
    repeats an earlier one (a singular mass matrix)."""
    prims = primitive_list(ctx, spec)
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


def primitive_list(ctx: ReadContext, spec: dict) -> list:
    """A body table's joint as (kind, axis vector, default suffix) per primitive, in joint
    order (repeats not checked; :func:`coordinate_names` names them)."""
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


def _read_body(ctx: ReadContext, spec: dict, index: int) -> Body:
    name = read_table_name(ctx, spec, index, "body", BODY_KEYS)
    parent = spec.get("parent")
    if not isinstance(parent, str):
        raise ctx.error(f"expected the parent body's name or '{GROUND}'", "parent")
    prims = _primitives(ctx, spec)
    coords = coordinate_names(ctx, spec, name, prims)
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


def coordinate_names(ctx: ReadContext, spec: dict, name: str, prims: list) -> list:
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
        check_name(ctx, c, "coordinate", "coordinates")
    return coords


def _read_dof(ctx: ReadContext, d: Dof, ds) -> Dof:
    """A coordinate's joint law (``[body.dof] NAME = {...}``) read into ``d``."""
    if not isinstance(ds, dict):
        raise ctx.error("expected a table of settings", f"dof.{d.name}")
    check_keys(ctx, ds, DOF_KEYS, f"dof.{d.name}")
    for key in DOF_KEYS - {"prescribed"}:
        if key in ds:
            setattr(d, key, ctx.expr(ds[key], f"dof.{d.name}.{key}"))
    if "gap" in ds:   # a backlash's width: a negative one has no meaning
        width = numeric_value(d.gap, ctx.values).real
        if not width >= 0:
            raise ctx.error(f"gap (the backlash's total width) must be >= 0 m or rad, got "
                            f"{width:g} with the parameter defaults", f"dof.{d.name}.gap")
    if "prescribed" in ds:
        d.prescribed = ctx.law(ds["prescribed"], f"dof.{d.name}.prescribed",
                               section_keys("dof")["prescribed"].choices,
                               "a prescribed coordinate's position law")
    return d






def _read_inertia(ctx: ReadContext, value) -> tuple:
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
GENERALIZED_FORCE_KEYS = allowed("generalized_force")


def model_from_dict(data: dict, source: str = "<python>",
                    source_hash: str = "") -> ModelDescription:
    """Build and validate a :class:`ModelDescription` from the TOML structure."""
    pctx = ReadContext(source, {})
    check_keys(pctx, data, TOP_KEYS)
    name = data.get("name")
    if name is None:
        raise pctx.error("the model needs a name (letters, digits and '_')", "name")
    check_name(pctx, name, "model", "name")
    description = data.get("description", "")
    problem = text_problem(description, "description")
    if problem:
        raise pctx.error(problem, "description")
    params, units = _read_parameters(pctx, data.get("parameters", {}))
    ctx = ReadContext(source, params)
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
                    [read_rod(ctx, r, i) for i, r in enumerate(rods)])
    ctx.body = None
    model.loads = [_read_load(ctx, ld, i) for i, ld in enumerate(tables_of(ctx, data, "load"))]
    model.outputs = [_read_output(ctx, od, i)
                     for i, od in enumerate(tables_of(ctx, data, "output"))]
    if data.get("ground_motion") is not None:
        model.ground_motion = _read_ground_motion(ctx, data["ground_motion"])
    model.generalized_forces = [_read_generalized_force(ctx, gf, i, model) for i, gf in
                                enumerate(tables_of(ctx, data, "generalized_force"))]
    model.effects = _read_effects(ctx, data.get("effects"), model)
    validate(model)
    return model


def _read_parameters(ctx: ReadContext, raw) -> tuple:
    """``[parameters]`` -> (name -> default, name -> unit text)."""
    params, units = {}, {}
    if not isinstance(raw, dict):
        raise ctx.error("[parameters] must be a table of name = value", "parameters")
    for pname, pval in raw.items():
        problem = name_problem(pname, parameter=True)
        if problem:
            raise ctx.error(f"parameter name: {problem}", f"parameters.{shown_text(pname)[1:-1]}")
        if isinstance(pval, dict):
            check_keys(ctx, pval, allowed("parameters"), f"parameters.{pname}")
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


def _read_load(ctx: ReadContext, ld: dict, i: int) -> Load:
    ctx.body = None
    check_keys(ctx, ld, allowed("load"), f"load[{i}]")
    lname = check_name(ctx, ld.get("name", f"load{i + 1}"), "load", f"load[{i}].name")
    kind = checked_choice(ctx, ld, "load", "kind", f"load[{i}].kind")
    frame = checked_choice(ctx, ld, "load", "frame", f"load[{i}].frame")
    if "law" not in ld:
        kinds = ", ".join(section_keys("load")["law"].choices)
        raise ctx.error("a load needs its magnitude over time, the key 'law': a table with "
                        f"type one of {kinds}, e.g. law = {{type = \"constant\", value = 1}}",
                        f"load[{i}].law")
    return Load(lname, str(ld.get("body")), kind,
                ctx.vector(ld.get("point", [0, 0, 0]), f"load[{i}].point"),
                ctx.axis(ld.get("direction", "z"), f"load[{i}].direction"),
                frame, ctx.law(ld["law"], f"load[{i}].law",
                                   section_keys("load")["law"].choices, "a load's law"))


def _read_output(ctx: ReadContext, od: dict, i: int) -> Output:
    ctx.body = None
    key = f"output[{i}]"
    check_keys(ctx, od, allowed("output"), key)
    oname = check_name(ctx, od.get("name"), "output", f"{key}.name")
    quantity = checked_choice(ctx, od, "output", "quantity", f"{key}.quantity")
    axis = checked_choice(ctx, od, "output", "axis", f"{key}.axis")
    point = od.get("point", [0, 0, 0])
    if not (isinstance(point, list) and len(point) == 3 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            and abs(v) <= MAX_MAGNITUDE for v in point)):
        raise ctx.error("point must be 3 finite numbers (m, body axes)", f"{key}.point")
    return Output(oname, str(od.get("body")), tuple(float(v) for v in point), quantity, axis)


def _read_generalized_force(ctx: ReadContext, gf: dict, i: int,
                            model: ModelDescription) -> GeneralizedForce:
    """A ``[[generalized_force]]`` table: its name, the free coordinate it acts on and its
    expression of parameters, q and u (that coordinate's position and rate), read by the safe
    parser; every problem names the element and the key."""
    ctx.body = None
    key = f"generalized_force[{i}]"
    name = gf.get("name")
    label = f"generalized force {shown_text(name) if isinstance(name, str) else f'#{i + 1}'}"

    def error(message, sub):
        return ctx.error(f"{label}: {message}", f"{key}.{sub}" if sub else key)
    for k in gf:
        if k not in GENERALIZED_FORCE_KEYS:
            raise error(f"unknown key{did_you_mean(k, GENERALIZED_FORCE_KEYS)}; expected one "
                        f"of {', '.join(sorted(GENERALIZED_FORCE_KEYS))}", k)
    for k in ("name", "coordinate", "expression"):
        if k not in gf:
            raise error(f"missing '{k}' ({section_keys('generalized_force')[k].doc})", k)
    problem = name_problem(name)
    if problem:
        raise error(f"name: {problem}", "name")
    problem = text_problem(gf.get("description", ""), "description")
    if problem:
        raise error(problem, "description")
    if any(b.elastic is not None for b in model.bodies):
        raise error("generalized forces act on the coordinates of rigid-body models; a model "
                    "of elastic rods has none", "coordinate")
    coordinate = gf["coordinate"]
    prescribed = [d.name for b in model.bodies for d in b.dofs if d.prescribed is not None]
    if not isinstance(coordinate, str) or coordinate not in model.coordinates:
        text = shown_text(str(coordinate))
        if coordinate in prescribed:
            raise error(f"coordinate {text} is prescribed (a driven motion): a force on it does "
                        "nothing; expected a free coordinate, one of "
                        f"{', '.join(model.coordinates)}", "coordinate")
        raise error(f"unknown coordinate {text}{did_you_mean(str(coordinate), model.coordinates)}"
                    f"; expected a free coordinate, one of {', '.join(model.coordinates)}",
                    "coordinate")
    return GeneralizedForce(name, coordinate, _force_expression(ctx, gf["expression"], model,
                                                                error), gf.get("description", ""))


def _force_expression(ctx: ReadContext, value, model: ModelDescription, error):
    """A generalized force's expression (N or N m) of numbers, parameters, q and u."""
    prescribed = [d.name for b in model.bodies for d in b.dofs if d.prescribed is not None]
    clash = [p for p in (FORCE_POSITION.name, FORCE_RATE.name) if p in model.parameters]
    if clash:
        what = "position" if clash[0] == FORCE_POSITION.name else "rate"
        raise error(f"the model has a parameter named '{clash[0]}', which a generalized force's "
                    f"expression reads as its coordinate's {what}; rename the parameter",
                    "expression")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = repr(value)     # a constant force: read (and bounded) as the text of a number
    if not isinstance(value, str):
        raise error(f"expected an expression of parameters, q and u, got "
                    f"{type(value).__name__} {shown_text(str(value))}", "expression")
    symbols = {**ctx.symbols, FORCE_POSITION.name: FORCE_POSITION, FORCE_RATE.name: FORCE_RATE}
    try:
        expr = parse_expression(value, symbols)
    except UnknownName as exc:
        other = (f"; '{exc.name}' is a coordinate: a generalized force sees only its own, as q "
                 "and u" if exc.name in model.coordinates + prescribed else
                 did_you_mean(exc.name, symbols))
        raise error(f"unknown symbol '{exc.name}' in {shown_text(value)}{other}; an expression "
                    "may use the parameters (declared under [parameters]), q and u",
                    "expression") from None
    except ExpressionError as exc:
        raise error(f"cannot read expression {shown_text(value)}: {exc.args[0]}",
                    "expression") from None
    if not isinstance(expr, sp.Expr):
        raise error(f"expected an expression, got {shown_text(value)}", "expression")
    # the parameter defaults must leave a function of q and u (1/(a - b) with a = b does not)
    with_defaults = expr.xreplace(ctx.values)
    if with_defaults.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise error(f"{shown_text(value)} has no finite value with the parameter defaults",
                    "expression")
    return expr


def _read_ground_motion(ctx: ReadContext, gm) -> GroundMotion:
    if not isinstance(gm, dict):
        raise ctx.error("[ground_motion] must be a table with 'direction' and an "
                        "'acceleration' or 'displacement' law", "ground_motion")
    check_keys(ctx, gm, allowed("ground_motion"), "ground_motion")
    if ("acceleration" in gm) == ("displacement" in gm):
        raise ctx.error("give exactly one of 'acceleration' or 'displacement' (a law)",
                        "ground_motion")
    if "acceleration" in gm:
        law = ctx.law(gm["acceleration"], "ground_motion.acceleration",
                      section_keys("ground_motion")["acceleration"].choices,
                      "a ground acceleration law")
    else:
        # differentiated twice: harmonic only (other motions are given as 'acceleration')
        law = ctx.law(gm["displacement"], "ground_motion.displacement",
                      section_keys("ground_motion")["displacement"].choices,
                      "a ground displacement law")
        w = 2 * sp.pi * law.args["frequency"]
        law = Law("harmonic", {"amplitude": -law.args["amplitude"] * w ** 2,
                               "frequency": law.args["frequency"],
                               "phase": law.args["phase"], "offset": sp.Integer(0)})
    return GroundMotion(ctx.axis(gm.get("direction", "z"), "ground_motion.direction"), law)


def _read_effects(ctx: ReadContext, effects, model: ModelDescription) -> tuple:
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
