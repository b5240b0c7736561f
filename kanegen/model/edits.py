"""Edits of a model as functions: each takes a :class:`~kanegen.model.builder.Model` (what a model
file holds, before validation) and returns a new one, leaving the argument untouched.

Studies and diagnose make variants of a user's model -- another posture, a joint law added, an
effect switched on, a degree of freedom released -- with these, and write the result with the
one writer (:func:`kanegen.model.writer.to_toml`); the model is validated once, when it is
described or built. Every edit checks that what it names exists and says so in one
:class:`~kanegen.errors.ModelError` otherwise. Units as in the model file (SI).
"""
from __future__ import annotations

import copy

from ..errors import ModelError, did_you_mean
from .builder import Model
from .description import EFFECTS, GROUND
from .schema import allowed

PRIMITIVES = ("tx", "ty", "tz", "rx", "ry", "rz")
# the primitives of each joint type with its defaults (axis, sequence, normal as the reader)
_FIXED_PRIMITIVES = {"fixed": [], "free": ["tx", "ty", "tz"]}


def _copy(model: Model) -> Model:
    return Model.from_dict(copy.deepcopy(model.to_dict()), model.source)


def _body(model: Model, name: str) -> dict:
    bodies = model.tables("body")
    for b in bodies:
        if b.get("name") == name:
            return b
    names = [b.get("name") for b in bodies]
    raise ModelError(f"no body '{name}'{did_you_mean(name, names)}", model.source, name)


def renamed(model: Model, name: str, description: str | None = None) -> Model:
    """The model under another name (the generated module's), with a new description when
    one is given."""
    out = _copy(model)
    out.data["name"] = name
    if description is not None:
        out.data["description"] = description
    return out


def set_parameter(model: Model, name: str, value: float, unit: str | None = None,
                  doc: str | None = None) -> Model:
    """A parameter added or its default changed (value in its unit; unit and doc kept unless
    given)."""
    return set_parameters(model, {name: (value, unit, doc)})


def set_parameters(model: Model, values: dict) -> Model:
    """Several parameters added or changed at once (one copy of the model): name ->
    (value, unit or None, doc or None), as :func:`set_parameter`."""
    out = _copy(model)
    params = out.data.setdefault("parameters", {})
    for name, (value, unit, doc) in values.items():
        old = params.get(name)
        entry = dict(old) if isinstance(old, dict) else {}
        entry["value"] = float(value)
        if unit is not None:
            entry["unit"] = unit
        if doc is not None:
            entry["doc"] = doc
        params[name] = entry if set(entry) != {"value"} else float(value)
    return out


def set_effects(model: Model, effects) -> Model:
    """The model with exactly these effects (in the canonical order)."""
    unknown = [e for e in effects if e not in EFFECTS]
    if unknown:
        raise ModelError(f"unknown effect '{unknown[0]}'{did_you_mean(unknown[0], EFFECTS)}",
                         model.source, key="effects")
    out = _copy(model)
    out.data["effects"] = [e for e in EFFECTS if e in effects]
    return out


def add_effects(model: Model, *effects, current=()) -> Model:
    """The model's effects (``current``: the effects it has now, e.g. the defaults its data
    imply when the file lists none) with ``effects`` added."""
    have = model.data.get("effects")
    base = list(current) if have is None else list(have)
    return set_effects(model, base + [e for e in effects if e not in base])


def reparent(model: Model, body: str, parent: str) -> Model:
    """``body`` carried by ``parent`` (another body or ``ground``) through the same joint."""
    out = _copy(model)
    if parent != GROUND:
        _body(out, parent)
    _body(out, body)["parent"] = parent
    return out


def set_dof(model: Model, body: str, coordinate: str, **law) -> Model:
    """Joint-law keys of one coordinate set (stiffness, damping, rest, cubic_stiffness,
    quadratic_damping, gap, bilinear_stiffness, friction, friction_velocity, prescribed: the
    schema's ``dof`` keys; numbers or parameter expressions), the others kept."""
    return set_dofs(model, {(body, coordinate): law})


def set_dofs(model: Model, laws: dict) -> Model:
    """Joint laws of several coordinates set at once (one copy of the model): (body,
    coordinate) -> joint-law keys, as :func:`set_dof`."""
    for (body, coordinate), law in laws.items():
        bad = [k for k in law if k not in allowed("dof")]
        if bad:
            raise ModelError(f"unknown joint-law key '{bad[0]}'"
                             f"{did_you_mean(bad[0], allowed('dof'))}", model.source, body,
                             f"dof.{coordinate}")
    out = _copy(model)
    for (body, coordinate), law in laws.items():
        table = _body(out, body).setdefault("dof", {})
        table[coordinate] = {**table.get(coordinate, {}), **law}
    return out


def set_body(model: Model, body: str, **keys) -> Model:
    """Body-table keys replaced (location, orientation, mass, mass_centre, inertia, ...)."""
    bad = [k for k in keys if k not in allowed("body")]
    if bad:
        raise ModelError(f"unknown body key '{bad[0]}'{did_you_mean(bad[0], allowed('body'))}",
                         model.source, body)
    out = _copy(model)
    _body(out, body).update(keys)
    return out


def keep_bodies(model: Model, names) -> Model:
    """Only the bodies ``names`` (each parent among them, or ground), with the loads and
    outputs on them."""
    names = list(names)
    out = _copy(model)
    kept = [_body(out, n) for n in names]
    for b in kept:
        if b.get("parent") not in names + [GROUND]:
            raise ModelError(f"body '{b['name']}' is carried by '{b.get('parent')}', which is "
                             "not kept; reparent it first", model.source, b["name"], "parent")
    out.data["body"] = kept
    for kind in ("load", "output"):
        if kind in out.data:
            out.data[kind] = [t for t in out.data[kind] if t.get("body") in names]
    return out


def joint_primitives(table: dict) -> list:
    """The primitive names (tx ... rz) of a body table's joint, in joint order."""
    joint = table.get("joint", "fixed")
    if joint == "dofs":
        return list(table.get("dofs", []))
    if joint in ("revolute", "prismatic"):
        axis = table.get("axis", "z" if joint == "revolute" else "x")
        if not isinstance(axis, str):
            raise ModelError("an edit names primitives by axis letter; this joint's axis is a "
                             "vector", table.get("name"), key="axis")
        return [("r" if joint == "revolute" else "t") + axis.lstrip("+-")]
    if joint in ("rotations", "free"):
        seq = str(table.get("sequence", "xyz")).translate(str.maketrans("123", "xyz"))
        return _FIXED_PRIMITIVES.get(joint, []) + [f"r{c}" for c in seq]
    if joint == "planar":
        normal = table.get("normal", "z")
        return [f"t{a}" for a in "xyz" if a != normal] + [f"r{normal}"]
    return []


def restrict_joint(model: Model, body: str, primitives) -> Model:
    """The body's joint reduced to ``primitives`` (a subset of its own, e.g. ["tz"]); the
    coordinates keep their names and joint laws, the others are held fixed."""
    out = _copy(model)
    table = _body(out, body)
    own = joint_primitives(table)
    missing = [p for p in primitives if p not in own]
    if missing:
        raise ModelError(f"the joint has no primitive '{missing[0]}' (it has "
                         f"{', '.join(own) or 'none'})", model.source, body, "joint")
    coords = table.get("coordinates") or [f"{body}_{p}" for p in own]
    keep = {p: c for p, c in zip(own, coords, strict=False) if p in primitives}
    for key in ("axis", "sequence", "normal"):
        table.pop(key, None)
    table["joint"], table["dofs"] = "dofs", [p for p in own if p in keep]
    if "coordinates" in table:
        table["coordinates"] = [keep[p] for p in table["dofs"]]
    if "dof" in table:
        table["dof"] = {c: v for c, v in table["dof"].items() if c in keep.values()}
    return out


def release_dof(model: Model, body: str, primitive: str, coordinate: str | None = None,
                **law) -> Model:
    """A degree of freedom the model holds fixed released: ``primitive`` (tx ... rz) appended to
    the body's joint as a coordinate (default name ``<body>_<primitive>``) with the joint-law
    keys ``law`` (a compliant joint: stiffness and damping)."""
    if primitive not in PRIMITIVES:
        raise ModelError(f"primitive must be one of {', '.join(PRIMITIVES)}, got "
                         f"'{primitive}'", model.source, body, "dofs")
    out = _copy(model)
    table = _body(out, body)
    own = joint_primitives(table)
    if primitive in own:
        raise ModelError(f"the joint already moves along '{primitive}'", model.source, body,
                         "joint")
    coords = table.get("coordinates")
    for key in ("axis", "sequence", "normal"):
        table.pop(key, None)
    table["joint"], table["dofs"] = "dofs", own + [primitive]
    name = coordinate or f"{body}_{primitive}"
    if coords is not None or coordinate is not None:
        table["coordinates"] = list(coords or [f"{body}_{p}" for p in own]) + [name]
    if law:
        table.setdefault("dof", {})[name] = dict(law)
    return out


def add_output(model: Model, name: str, body: str, quantity: str = "acceleration",
               axis: str = "z", point=(0.0, 0.0, 0.0)) -> Model:
    """An ``[[output]]`` channel: a body point's displacement, velocity or absolute
    acceleration along a ground axis (m, m/s, m/s^2)."""
    _body(model, body)
    out = _copy(model)
    out.data.setdefault("output", []).append({"name": name, "body": body, "point": list(point),
                                              "quantity": quantity, "axis": axis})
    return out


def _coordinates(model: Model) -> tuple:
    """(free, prescribed) coordinate names of a model's bodies, named by the reader's own rules
    (given, ``<body>_<primitive>``, or ``<body>_q<i>``)."""
    from .context import ReadContext
    from .reader import coordinate_names, primitive_list
    ctx = ReadContext(model.source, {})
    free, prescribed = [], []
    for b in model.tables("body"):
        ctx.body = b.get("name")
        laws = b.get("dof") if isinstance(b.get("dof"), dict) else {}
        for c in coordinate_names(ctx, b, b.get("name"), primitive_list(ctx, b)):
            law = laws.get(c)
            (prescribed if isinstance(law, dict) and "prescribed" in law else free).append(c)
    return free, prescribed


def add_generalized_force(model: Model, name: str, coordinate: str, expression: str,
                          description: str = "") -> Model:
    """A ``[[generalized_force]]`` acting on the free coordinate ``coordinate``: ``expression``
    (N or N m) of numbers, parameters, ``q`` and ``u`` (that coordinate's position in m or
    rad, rate in m/s or rad/s), e.g. ``"-c2*abs(u)*u"``. The name must be free among the
    model's names; the parameters it uses must be the model's (add them with
    :func:`set_parameters`: the expression itself is checked when the model is described)."""
    names = {str(k) for k in model.data.get("parameters") or {}}
    for kind in ("body", "rod", "load", "output", "generalized_force"):
        names |= {str(t.get("name")) for t in model.tables(kind)}
    free, prescribed = _coordinates(model)
    if name in names or name in free + prescribed:
        raise ModelError(f"the name '{name}' is already used in the model; a generalized force "
                         "needs a name of its own", model.source, key="generalized_force.name")
    if coordinate not in free:
        what = ("is prescribed (a driven motion), not a free coordinate"
                if coordinate in prescribed else
                f"is not a coordinate of the model{did_you_mean(coordinate, free)}")
        raise ModelError(f"generalized force '{name}': '{coordinate}' {what}; the free "
                         f"coordinates are {', '.join(free) or 'none'}", model.source,
                         key="generalized_force.coordinate")
    out = _copy(model)
    table = {"name": name, "coordinate": coordinate, "expression": expression}
    if description:
        table["description"] = description
    out.data.setdefault("generalized_force", []).append(table)
    return out
