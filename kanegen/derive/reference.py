"""A second, independent formulation for verification: SymPy's own ``KanesMethod``.

Builds the whole model in global frames with ``sympy.physics.mechanics`` (bodies, forces,
kinematic differential equations u = dq/dt) and lets ``KanesMethod.kanes_equations`` expand
M and F symbolically, then ``lambdify``s them. This is the plain-SymPy route the tree kernels
replace: exact but O(n^2)-symbolic and slow beyond a handful of bodies, so it is meant for tests
and the baseline benchmark only. The base motion is included as the uniform inertia force
-m a_ground on every body (a translating base frame), an independent statement of the same
physics as the kernel's moving-base acceleration.
"""
from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

from ..model.description import FORCE_POSITION, FORCE_RATE, GROUND, ModelDescription
from .kinematics import build_joint_chain


def _law_expr(law, t):
    a = law.args
    if law.kind == "constant":
        return a["value"]
    if law.kind == "harmonic":
        return a["amplitude"] * sp.sin(2 * sp.pi * a["frequency"] * t + a["phase"]) + a["offset"]
    if law.kind == "constant_rate":
        return a["initial"] + a["rate"] * t
    raise NotImplementedError(f"reference formulation has no law '{law.kind}'")


def _joint_law_force(d, q, u, effects):
    """The joint laws of one coordinate written on their own (not kane.py's rows): the spring
    with its backlash as one dead zone, dampers, friction, cubic and bilinear springs."""
    x = q - d.rest
    if "backlash" in effects:   # no spring force inside the gap |x| <= g/2
        h = d.gap / 2
        force = -d.stiffness * sp.Piecewise((x - h, x > h), (x + h, x < -h), (0, True))
    else:
        force = -d.stiffness * x
    if "viscous_damping" in effects:
        force += -d.damping * u
    if "coulomb_friction" in effects:
        force += -d.friction * sp.tanh(u / d.friction_velocity)
    if "cubic_stiffness" in effects:
        force += -d.cubic_stiffness * x ** 3
    if "quadratic_damping" in effects:
        force += -d.quadratic_damping * u ** 2 * sp.sign(u)
    if "bilinear_stiffness" in effects:
        force += sp.Piecewise((-d.bilinear_stiffness * x, x < 0), (0, True))
    return force


def kanes_method(model: ModelDescription, simplify=False):
    """(M, F, q symbols, u symbols, parameter symbols, t) from SymPy's KanesMethod."""
    t = me.dynamicsymbols._t
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    frames, points = {GROUND: N}, {GROUND: O}
    q_all, u_all, kd, bodies, loads = [], [], [], [], []
    coord_fun = {}
    for b in model.bodies:
        coords = []
        for d in b.dofs:
            if d.prescribed is None:
                q = me.dynamicsymbols(f"q_{d.name}")
                u = me.dynamicsymbols(f"u_{d.name}")
                q_all.append(q)
                u_all.append(u)
                kd.append(q.diff(t) - u)
                coords.append(q)
            else:
                coords.append(_law_expr(d.prescribed, t))
            coord_fun[d.name] = coords[-1]
        frame, point = build_joint_chain(b, coords, frames[b.parent], points[b.parent],
                                         b.location, b.name)
        frames[b.name], points[b.name] = frame, point
    # velocities: points are defined by positions, set them from O
    for b in model.bodies:
        pt = points[b.name]
        pt.set_vel(N, pt.pos_from(O).dt(N))
    g = sp.Matrix(model.gravity) if "gravity" in model.effects else sp.zeros(3, 1)
    gvec = g[0] * N.x + g[1] * N.y + g[2] * N.z
    a_base = me.Vector(0)
    base_sym = sp.Symbol("a_ground", real=True)
    if model.ground_motion is not None:
        d = model.ground_motion.direction
        a_base = base_sym * (d[0] * N.x + d[1] * N.y + d[2] * N.z)
    for b in model.bodies:
        fr, pt = frames[b.name], points[b.name]
        c = b.mass_centre
        cm = pt.locatenew(f"{b.name}_cm", c[0] * fr.x + c[1] * fr.y + c[2] * fr.z)
        cm.set_vel(N, cm.pos_from(O).dt(N))
        Imat = sp.Matrix(b.inertia)
        inertia = me.inertia(fr, Imat[0, 0], Imat[1, 1], Imat[2, 2], Imat[0, 1], Imat[1, 2],
                             Imat[0, 2])
        body = me.RigidBody(b.name, cm, fr, b.mass, (inertia, cm))
        bodies.append(body)
        loads.append((cm, b.mass * gvec - b.mass * a_base))
    load_syms = []
    for ld in model.loads:
        fr, pt = frames[ld.body], points[ld.body]
        mag = sp.Symbol(f"in_{ld.name}", real=True)
        load_syms.append(mag)
        base = N if ld.frame == "ground" else fr
        vec = mag * (ld.direction[0] * base.x + ld.direction[1] * base.y + ld.direction[2] * base.z)
        if ld.kind == "torque":
            loads.append((fr, vec))
        else:
            c = ld.point
            ap = pt.locatenew(f"{ld.name}_pt", c[0] * fr.x + c[1] * fr.y + c[2] * fr.z)
            ap.set_vel(N, ap.pos_from(O).dt(N))
            loads.append((ap, vec))
    kane = me.KanesMethod(N, q_ind=q_all, u_ind=u_all, kd_eqs=kd)
    fr, frstar = kane.kanes_equations(bodies, loads)
    M = kane.mass_matrix
    F = kane.forcing
    # the joint laws (springs with their backlash, dampers linear and quadratic, friction,
    # cubic and bilinear springs) and the generalized forces act directly on the coordinates
    effects = set(model.effects)
    i = 0
    for b in model.bodies:
        for d in b.dofs:
            if d.prescribed is not None:
                continue
            F[i] += _joint_law_force(d, q_all[i], u_all[i], effects)
            # the model's generalized forces on it, each with q, u its coordinate and rate
            for gf in model.generalized_forces:
                if gf.coordinate == d.name:
                    F[i] += gf.expression.subs({FORCE_POSITION: q_all[i], FORCE_RATE: u_all[i]},
                                               simultaneous=True)
            i += 1
    qs = [sp.Symbol(f"q_{c}", real=True) for c in model.coordinates]
    us = [sp.Symbol(f"u_{c}", real=True) for c in model.coordinates]
    rep = dict(zip(u_all, us, strict=False))
    rep.update(dict(zip(q_all, qs, strict=False)))
    ts = sp.Symbol("t", real=True)
    M = M.subs(rep).subs(t, ts)
    F = F.subs(rep).subs(t, ts)
    params = [sp.Symbol(p, real=True) for p in model.parameters]
    inputs = load_syms + ([base_sym] if model.ground_motion is not None else [])
    return M, F, qs, us, params, ts, inputs


def lambdified(model: ModelDescription):
    """Numerical M(q, p, t) and F(q, u, t, p, inputs) from :func:`kanes_method`."""
    import numpy as np
    M, F, qs, us, params, ts, inputs = kanes_method(model)
    fM = sp.lambdify([qs, params, ts], M, "numpy")
    fF = sp.lambdify([qs, us, ts, params, inputs], F, "numpy")

    def mass(q, p, t=0.0):
        return np.array(fM(list(q), list(p), t), dtype=float)

    def forcing(q, u, t, p, w=()):
        return np.array(fF(list(q), list(u), t, list(p), list(w)), dtype=float).ravel()
    return mass, forcing
