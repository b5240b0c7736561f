"""Stage 2 (derive): kinematics — joint-local quantities derived with ``sympy.physics.mechanics``.

This module is the one adapter between kanegen and SymPy's mechanics API. For each joint it
builds the chain of primitive motions with ``ReferenceFrame.orient_axis`` and
``Point.locatenew`` and reads off, in the child body's axes:

* ``E``  (3x3) — direction cosines, parent components -> child components;
* ``r``  (3)   — child origin relative to the parent origin, parent components (m);
* ``S``  (6 x n_free) — partial angular velocities (rows 0-2) and partial velocities of the
  child origin (rows 3-5) of the joint's free generalized speeds; u = dq/dt;
* ``v_prescribed`` (6) — joint velocity due to prescribed coordinates;
* ``c`` (6) — the velocity-product part of the joint acceleration, d/dt(S) u (+ prescribed
  accelerations), taken component-wise in child axes.

These are small (a joint has at most six coordinates), so they stay cheap at any model size;
the tree assembly of Kane's equations happens in the generated kernel (see
:mod:`kanegen.derive.kane`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.physics import mechanics as me

from ..model.description import Body, Dof, ModelDescription


@dataclass
class JointKinematics:
    body: str
    free: list          # coordinate names of free DOFs
    prescribed: list    # coordinate names of prescribed DOFs
    E: sp.Matrix
    r: sp.Matrix
    S: sp.Matrix
    v_prescribed: sp.Matrix
    c: sp.Matrix


def coordinate_symbols(name: str):
    """Plain symbols (q, u, du/dt) used for a coordinate in generated code."""
    return (sp.Symbol(f"q_{name}", real=True), sp.Symbol(f"u_{name}", real=True),
            sp.Symbol(f"ud_{name}", real=True))


def build_joint_chain(body: Body, coords, parent_frame, parent_point, location, frame_name):
    """Frames and points of a joint's primitive chain on top of SymPy mechanics.

    ``coords`` are the joint's coordinates (dynamic symbols or time functions), one per
    primitive. Returns (child frame, child origin point).
    """
    frame, point = parent_frame, parent_point.locatenew(f"{frame_name}_joint",
                                                         _vec(parent_frame, location))
    angles = [sp.sympify(a) for a in getattr(body, "orientation", (0, 0, 0))]
    if any(a != 0 for a in angles):
        new = me.ReferenceFrame(f"{frame_name}_o")
        new.orient_body_fixed(frame, angles, "xyz")
        frame = new
    for i, (dof, q) in enumerate(zip(body.dofs, coords, strict=False)):
        axis = _vec(frame, dof.axis)
        if dof.kind == "r":
            new = me.ReferenceFrame(f"{frame_name}_{i}")
            new.orient_axis(frame, axis, q)
            frame = new
        else:
            point = point.locatenew(f"{frame_name}_p{i}", q * axis)
    if frame is parent_frame:  # fixed or pure translation: child axes parallel to parent
        new = me.ReferenceFrame(f"{frame_name}_f")
        new.orient_axis(parent_frame, parent_frame.z, 0)
        frame = new
    return frame, point


def _vec(frame, components):
    axes = (frame.x, frame.y, frame.z)
    return sum((sp.sympify(c) * e for c, e in zip(components, axes, strict=False)),
               me.Vector(0))


def joint_kinematics(body: Body) -> JointKinematics:
    """Joint-local kinematics of one body (see module docstring).

    Joints of the same kind (primitive list, fixed orientation, prescribed pattern) share one
    SymPy derivation with placeholder coordinates; only the names and the joint location differ
    (the location enters r alone). A 13-segment tree of free joints derives three joints, not 13.
    """
    signature = (tuple((d.kind, tuple(d.axis), d.prescribed is None) for d in body.dofs),
                 tuple(sp.sympify(a) for a in body.orientation))
    E, r, wv_free, vp, c = _generic_joint(signature)
    rename = {}
    for i, d in enumerate(body.dofs):
        for generic, actual in zip(_placeholders(i), coordinate_symbols(d.name), strict=False):
            rename[generic] = actual
    sub = lambda m: m.xreplace(rename)  # noqa: E731 -- plain symbol renaming
    r = sub(r) + sp.Matrix(body.location)
    free = [d.name for d in body.dofs if d.prescribed is None]
    presc = [d.name for d in body.dofs if d.prescribed is not None]
    return JointKinematics(body.name, free, presc, sub(E), r, sub(wv_free), sub(vp), sub(c))


def _placeholders(i):
    return (sp.Symbol(f"q_kgjoint{i}", real=True), sp.Symbol(f"u_kgjoint{i}", real=True),
            sp.Symbol(f"ud_kgjoint{i}", real=True))


@lru_cache(maxsize=None)
def _generic_joint(signature):
    prims, orientation = signature
    dofs = [Dof(f"kgjoint{i}", kind, axis, prescribed=None if free else _PRESCRIBED)
            for i, (kind, axis, free) in enumerate(prims)]
    body = Body("kgjoint", "ground", "dofs", dofs, (0, 0, 0), sp.Integer(0), (0, 0, 0),
                ((0, 0, 0),) * 3, orientation)
    t = me.dynamicsymbols._t
    qd = [me.dynamicsymbols(f"kgq{i}") for i in range(len(dofs))]
    P = me.ReferenceFrame("P")
    O = me.Point("O")
    B, Q = build_joint_chain(body, qd, P, O, (0, 0, 0), "B")
    omega = B.ang_vel_in(P).to_matrix(B)
    r_vec = Q.pos_from(O)
    v = r_vec.dt(P).to_matrix(B)
    qs = [_placeholders(i) for i in range(len(dofs))]
    to_plain = {qd[i].diff(t): qs[i][1] for i in range(len(dofs))}
    subs_q = {qd[i]: qs[i][0] for i in range(len(dofs))}
    wv = omega.col_join(v).subs(to_plain).subs(subs_q)
    E = B.dcm(P).subs(subs_q)
    r = r_vec.to_matrix(P).subs(subs_q)
    S_cols, vp, c = [], sp.zeros(6, 1), sp.zeros(6, 1)
    for i, d in enumerate(dofs):
        q, u, ud = qs[i]
        col = wv.diff(u)
        if d.prescribed is None:
            S_cols.append(col)
        else:
            vp += col * u
            c += col * ud
        c += wv.diff(q) * u
    S = sp.Matrix.hstack(*S_cols) if S_cols else sp.zeros(6, 0)
    return _tidy(E), _tidy(r), _tidy(S), _tidy(vp), _tidy(c)


_PRESCRIBED = object()  # marks a prescribed primitive in a generic joint (law irrelevant here)


def _tidy(m: sp.Matrix) -> sp.Matrix:
    # trigsimp is cheap on joint-sized expressions and makes the equations listing readable
    return m.applyfunc(
        lambda e: sp.trigsimp(sp.expand(e)) if e.has(sp.sin, sp.cos) else sp.expand(e))


def model_kinematics(model: ModelDescription) -> list:
    """Joint kinematics of every body, in the model's (parent-first) order."""
    return [joint_kinematics(b) for b in model.bodies]
