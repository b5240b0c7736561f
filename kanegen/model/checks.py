"""Whole-model checks after reading: a tree (unique names, known parents, no cycles), one
namespace for every name, mass properties, rods and their sections."""
from __future__ import annotations

import sympy as sp

from ..errors import ModelError, did_you_mean
from .description import GROUND, Body, ModelDescription, topological_order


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
    parent = {b.name: b.parent for b in model.bodies}
    num = {sp.Symbol(k, real=True): v for k, v in model.parameters.items()}
    subtree_mass = {b.name: float(b.mass.subs(num)) for b in model.bodies}
    for n in reversed(topological_order(model)):
        if parent[n] != GROUND:
            subtree_mass[parent[n]] += subtree_mass[n]
    for b in model.bodies:
        if b.dofs and subtree_mass[b.name] <= 0.0:
            raise ModelError("this body and all bodies it carries have zero mass, so its "
                             "coordinates have no inertia (singular mass matrix)", model.source,
                             b.name, "mass")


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
