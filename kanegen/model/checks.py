"""Whole-model checks after reading: a tree (unique names, known parents, no cycles), one
namespace for every name, mass properties, rods and their sections."""
from __future__ import annotations

import numpy as np
import sympy as sp

from ..errors import ModelError, did_you_mean
from .description import GROUND, Body, ModelDescription
from .rod_reader import rod_value_problem


def validate(model: ModelDescription):
    """Whole-model checks: a tree (unique names, known parents, no cycles), one namespace, loads
    and outputs on known bodies, free coordinates, rods, physical mass properties, and inertia
    behind every coordinate."""
    _check_tree(model)
    _check_namespace(model)
    names = [b.name for b in model.bodies]
    for kind, items in (("output", model.outputs), ("load", model.loads)):
        for item in items:
            if item.body not in names:
                raise ModelError(f"{kind} '{item.name}' is on unknown body '{item.body}'"
                                 f"{did_you_mean(item.body, names)}", model.source, None,
                                 f"{kind}.body")
    if not model.coordinates:
        raise ModelError("the model has no free coordinates (all joints fixed or prescribed)",
                         model.source)
    _validate_rods(model)
    for b in model.bodies:
        check_inertia(model.source, b, model.parameters)
    _check_subtree_mass(model)


def _check_tree(model: ModelDescription):
    """Unique body names, parents that exist, no body its own ancestor."""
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


def _check_subtree_mass(model: ModelDescription):
    """A body with no mass anywhere below it makes the mass matrix singular (kg)."""
    num = {sp.Symbol(k, real=True): v for k, v in model.parameters.items()}
    check_subtree_masses(model.source, {b.name: b.parent for b in model.bodies},
                         {b.name: float(b.mass.subs(num)) for b in model.bodies},
                         {b.name for b in model.bodies if b.dofs})


def check_subtree_masses(source, parents: dict, masses: dict, moving, note=None):
    """Every body in ``moving`` (those with coordinates) carries some mass: its own or that of
    a body below it (``parents``: body -> parent; ``masses``: body -> kg). ``note``: body ->
    text appended to the message (which parameters made it so)."""
    total = dict.fromkeys(parents, 0.0)
    for name, m in masses.items():
        node = name
        while node in total:      # up to the ground (the tree has no cycles)
            total[node] += m
            node = parents[node]
    for name in parents:
        if name in moving and not total[name] > 0.0:
            raise ModelError(f"this body and all bodies it carries have zero mass"
                             f"{note(name) if note else ''}, so its coordinates have no "
                             "inertia (singular mass matrix)", source, name, "mass")


def _check_namespace(model: ModelDescription):
    """One namespace for every name in a model: parameters, bodies (and rods), coordinates
    (prescribed ones included), loads, outputs and generalized forces never share a name, so
    no name can stand for two things in the equations or in the generated code."""
    seen = {}

    def claim(name, what, body, key):
        if name in seen:
            other, other_body = seen[name]
            where = f" of body '{other_body}'" if other_body else ""
            raise ModelError(f"{what} name '{name}' is already used by a {other}{where}; every "
                             "name in a model (parameter, body, coordinate, load, output, "
                             "generalized force) must be unique", model.source, body, key)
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
    for i, gf in enumerate(model.generalized_forces):
        claim(gf.name, "generalized force", None, f"generalized_force[{i}].name")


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


def check_inertia(ctx_source: str, body: Body, values: dict):
    """Physical checks on numeric mass properties (positive mass, triangle inequality)."""
    # xreplace, not subs: a plain substitution of numbers, ten times faster on human13
    num = {sp.Symbol(k, real=True): sp.Float(v) for k, v in values.items()}
    check_mass_properties(ctx_source, body.name, float(sp.sympify(body.mass).xreplace(num)),
                          [[float(sp.sympify(e).xreplace(num)) for e in row]
                           for row in body.inertia])


def check_mass_properties(source, body: str, mass: float, inertia, note: str = ""):
    """A mass (kg) >= 0 and an inertia (3x3 about the mass centre, kg m^2) a rigid body can
    have: no negative principal moment, the triangle inequality. ``note`` is appended to the
    message (which parameter values made it so)."""
    if not mass >= 0:
        raise ModelError(f"mass must be >= 0 kg, got {mass:g}{note}", source, body, "mass")
    ev = np.linalg.eigvalsh(np.asarray(inertia, dtype=float))
    tol = 1e-12 * max(1.0, abs(ev).max())
    if ev.min() < -tol:
        raise ModelError(f"inertia has a negative principal moment ({ev.min():g} kg m^2); "
                         f"expected moments >= 0{note}", source, body, "inertia")
    a, b, c = ev
    if a + b < c - tol or a + c < b - tol or b + c < a - tol:
        raise ModelError(f"principal moments {a:g}, {b:g}, {c:g} kg m^2 break the triangle "
                         f"inequality (no rigid body has them){note}", source, body, "inertia")


# ----------------------------------------------------------------------------------------
# the same checks on parameter values given after the model was compiled
# ----------------------------------------------------------------------------------------
_COMPILED_EXPRESSIONS = {}   # id(metadata) -> (metadata, parsed mass properties and rods)


def _metadata_expressions(meta: dict) -> dict:
    """The mass properties and rod lengths and offsets of a compiled model's metadata, parsed
    once: {"bodies": [(name, mass, inertia (9)), ...], "rods": [(name, key, expr), ...],
    "symbols": name -> Symbol, "names": the parameters they use}."""
    hit = _COMPILED_EXPRESSIONS.get(id(meta))
    if hit is not None and hit[0] is meta:
        return hit[1]
    from .expressions import parse_expression
    symbols = {n: sp.Symbol(n, real=True) for n in meta["parameters"]}
    out = {"symbols": symbols,
           "bodies": [(b, parse_expression(m, symbols),
                       [parse_expression(e, symbols) for e in inertia])
                      for b, m, inertia in zip(meta["bodies"], meta.get("masses", []),
                                               meta.get("inertias", []), strict=False)],
           "rods": [(rod, key, parse_expression(str(spec[key]), symbols))
                    for rod, spec in meta.get("rods", {}).items()
                    for key in ("length", "offset") if key in spec]}
    out["gaps"] = [(c, b, parse_expression(g, symbols))
                   for c, b, g in zip(meta.get("coordinates", []),
                                      meta.get("coordinate_bodies", []), meta.get("gaps", []),
                                      strict=False) if g != "0"]
    out["names"] = {s.name for _, m, inertia in out["bodies"] for e in (m, *inertia)
                    for s in e.free_symbols} | {s.name for *_, e in out["rods"] + out["gaps"]
                                                for s in e.free_symbols}
    _COMPILED_EXPRESSIONS[id(meta)] = (meta, out)
    return out


def check_parameter_values(meta: dict, values: dict, given) -> None:
    """The model file's checks on values of its parameters given later (``values``: every
    parameter -> value; ``given``: the names set by the caller), from a compiled model's
    ``metadata``: masses >= 0, inertias a rigid body can have, mass behind every coordinate,
    rod lengths > 0 and offsets >= 0, backlash gaps >= 0. Raises :class:`ModelError` naming
    the model, the body, the key, the parameters given that enter it and what is expected.
    Values equal to the defaults (checked when the model file was read) are not checked
    again."""
    changed = {k for k in given
               if values[k] != meta["defaults"][meta["parameters"].index(k)]}
    parsed = _metadata_expressions(meta) if changed else None
    if not changed or not changed & parsed["names"]:     # no mass property, no rod size
        return
    from .expressions import ExpressionError, numeric_value
    sym = parsed["symbols"]
    subs = {sym[k]: sp.Float(float(v)) for k, v in values.items()}
    source = f"model '{meta['name']}'"

    def note(*exprs):
        names = sorted({s.name for e in exprs for s in e.free_symbols} & changed)
        unit = dict(zip(meta["parameters"], meta.get("units", []), strict=False))
        return " with " + ", ".join(f"{k} = {values[k]:g}{' ' if unit.get(k) else ''}"
                                    f"{unit.get(k, '')}" for k in names) if names else ""

    def value(expr, body, key):
        try:
            return numeric_value(expr, subs).real
        except ExpressionError:
            raise ModelError(f"{key} {expr} has no finite value{note(expr)}", source, body,
                             key) from None

    for rod, key, expr in parsed["rods"]:
        if changed & {s.name for s in expr.free_symbols}:
            problem = rod_value_problem(key, value(expr, rod, key))
            if problem:
                raise ModelError(problem + note(expr), source, rod, key)
    for coordinate, body, expr in parsed["gaps"]:
        if changed & {s.name for s in expr.free_symbols}:
            key = f"dof.{coordinate}.gap"
            width = value(expr, body, key)
            if not width >= 0:
                raise ModelError(f"gap (the backlash's total width) must be >= 0 m or rad, got "
                                 f"{width:g}{note(expr)}", source, body, key)
    for body, mass, inertia in parsed["bodies"]:
        if changed & {s.name for e in (mass, *inertia) for s in e.free_symbols}:
            matrix = np.reshape([value(e, body, "inertia") for e in inertia], (3, 3))
            check_mass_properties(source, body, value(mass, body, "mass"), matrix,
                                  note(mass, *inertia))
    mass_of = {b: m for b, m, _ in parsed["bodies"]}
    if changed & {s.name for m in mass_of.values() for s in m.free_symbols}:
        parents = dict(zip(meta["bodies"], meta["parents"], strict=True))

        def carried(body):     # the masses of body and of every body below it
            return [mass_of[b] for b in parents
                    if body in _ancestors(b, parents) or b == body]
        check_subtree_masses(source, parents,
                             {b: value(m, b, "mass") for b, m in mass_of.items()},
                             set(meta.get("coordinate_bodies", [])) | set(meta.get("rods", {})),
                             note=lambda body: note(*carried(body)))


def _ancestors(body, parents) -> list:
    out = []
    while parents.get(body, GROUND) != GROUND:
        body = parents[body]
        out.append(body)
    return out
