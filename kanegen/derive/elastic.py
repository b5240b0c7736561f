"""Stages 3-4 for elastic rods: assumed modes, section kinematics and Kane's equations.

A model of ``[[rod]]`` tables is a tree of uniform elastic rods in the x-y plane, each turning
about z by a prescribed angle relative to its parent (the ground, about ``location``, or the
parent rod's *deformed* tip). Rod k's material section x in [0, l_k] sits at

    r_k(x) = O_k + (s_k + x + u_k(x)) e_x^k + v_k(x) e_y^k,
    u_k(x) = sum_i phi_i(x / l_k) a_ki,   v_k(x) = sum_i phi_i(x / l_k) b_ki,

(v only with ``fields = "in_plane"``), s_k the rod's offset from its pivot. The amplitudes
a_ki, b_ki (m) are the generalized coordinates, u = dq/dt the generalized speeds.

**Continuity between rods.** Displacement continuity u_k(0) = u_{k-1}(l_{k-1}) (the seed's
Eq. 25) is enforced *exactly, by constraint elimination*: rod k is attached kinematically to the
deformed tip of its parent, and its own field is measured from there with shape functions that
vanish at x = 0. For the seed's free-free family cos(eta pi x / l) the constraint
sum_eta A_eta = u_{k-1}(l) is solved for A_0, which leaves the functions cos(eta pi x/l) - 1,
eta >= 1 (``cosine`` on an attached base). The continuity of the axial force
E_k A_k u_k'(0) = E_{k-1} A_{k-1} u_{k-1}'(l) is the natural boundary condition of Kane's
(weak) form and is met as modes are added. A penalty spring was not chosen: it adds an
artificial stiff mode, an error that depends on the penalty value and an ill-conditioned mass-
stiffness pair; elimination is exact and keeps M symmetric positive definite.

**Kane's equations.** With partial velocities v^r(x) of the sections, F_r + F*_r = 0 with
F*_r = -sum_k int rho_k A_k a_k(x) . v^r(x) dx. The section acceleration comes from SymPy
mechanics once, for a generic section of a rotating rod (:func:`section_kinematics`);
the base point's acceleration and partial velocities are the parent's tip values carried along
the tree. Integrals over x reduce to the family's exact mode integrals
(:class:`~kanegen.derive.modes.ModeFamily`), so the Galerkin projection is a substitution, not
numerical quadrature. The result is explicit: each entry of M(q, t) and of each
generalized-force kind as a SymPy expression (:class:`RodEquations`), printed by
:mod:`kanegen.codegen` into the same C/Cython kernels the rigid-body models use.

Units: SI (m, kg, s, N); angles in rad; beta in 1/s.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp
from sympy.physics import mechanics as me

from ..model.description import GROUND, ModelDescription
from .kinematics import coordinate_symbols
from .modes import ModeFamily, mode_family
from .topology import Topology, build_topology

# ----------------------------------------------------------------------------------------
# Generic section kinematics of a rotating rod (SymPy mechanics, derived once)
# ----------------------------------------------------------------------------------------
W, WD, XS, SOFF = sp.symbols("kg_W kg_Wd kg_x kg_s", real=True)
FIELD = dict(zip(("U", "Ud", "Udd", "V", "Vd", "Vdd"),
                 sp.symbols("kg_U kg_Ud kg_Udd kg_V kg_Vd kg_Vdd", real=True), strict=False))
# test functions: the shape of own mode i at x, for axial (Phi) and transverse (Psi) partials
PHI, PSI = sp.Symbol("kg_Phi", real=True), sp.Symbol("kg_Psi", real=True)
_FIELD_SET = frozenset(FIELD.values()) | {PHI, PSI}


@lru_cache(maxsize=None)
def section_kinematics():
    """Velocity and acceleration of a rod section relative to the rod's base point, in rod
    axes (x along the rod), from ``sympy.physics.mechanics``:

    frame B turns about N.z by theta(t) (rate W, acceleration Wd); the section is at
    (s + x + U) B.x + V B.y with field values U(t), V(t). Returns (v_rel, a_rel), each a
    2-tuple of expressions in W, Wd, x, s, U, Ud, Udd, V, Vd, Vdd.
    """
    t = me.dynamicsymbols._t
    theta, U, V = me.dynamicsymbols("kg_theta kg_Ut kg_Vt")
    N = me.ReferenceFrame("N")
    B = me.ReferenceFrame("B")
    B.orient_axis(N, N.z, theta)
    O = me.Point("O")
    P = O.locatenew("P", (SOFF + XS + U) * B.x + V * B.y)
    r = P.pos_from(O)
    v = r.dt(N)
    a = v.dt(N)
    plain = {theta.diff(t, 2): WD, theta.diff(t): W, U.diff(t, 2): FIELD["Udd"],
             U.diff(t): FIELD["Ud"], V.diff(t, 2): FIELD["Vdd"], V.diff(t): FIELD["Vd"]}
    plain2 = {U: FIELD["U"], V: FIELD["V"]}

    def comps(vec):
        m = vec.to_matrix(B)
        return tuple(sp.expand(m[i].subs(plain).subs(plain2)) for i in range(2))
    return comps(v), comps(a)


def _split_acceleration(expr):
    """Kinds of a relative-acceleration component: 'inertia' (field accelerations), 'centrifugal'
    (W^2), 'coriolis' (W x field rates), 'euler' (Wd); checked to add up."""
    expr = sp.expand(expr)
    parts = {"inertia": sp.S(0), "centrifugal": sp.S(0), "coriolis": sp.S(0), "euler": sp.S(0)}
    for term in sp.Add.make_args(expr):
        if term.has(FIELD["Udd"]) or term.has(FIELD["Vdd"]):
            parts["inertia"] += term
        elif term.has(WD):
            parts["euler"] += term
        elif term.has(FIELD["Ud"]) or term.has(FIELD["Vd"]):
            parts["coriolis"] += term
        elif term.has(W):
            parts["centrifugal"] += term
        else:
            raise AssertionError(f"unclassified acceleration term {term}")
    return parts


# ----------------------------------------------------------------------------------------
# Planar vectors over the rods' frames
# ----------------------------------------------------------------------------------------
class PlanarVector:
    """sum_k c_k e_axis^frame: a vector in the plane kept as components on the unit vectors of
    several frames (frame -1 is the ground), so that dot products need one cos/sin of an angle
    difference instead of products of rotation matrices."""

    __slots__ = ("terms",)

    def __init__(self, terms=None):
        self.terms = dict(terms or {})

    def __add__(self, other):
        out = dict(self.terms)
        for k, v in other.terms.items():
            out[k] = out.get(k, 0) + v
        return PlanarVector(out)

    def scale(self, c):
        return PlanarVector({k: c * v for k, v in self.terms.items()})

    def map(self, fn):
        return PlanarVector({k: fn(v) for k, v in self.terms.items()})


class _Angles:
    """Absolute angles Theta_k of the rod frames (sums of the prescribed joint angles along the
    path from the ground) and the unit-vector dot products between frames."""

    def __init__(self, path_angles: list):
        self.path = path_angles          # per rod: list of angle symbols from the ground

    def theta(self, frame):
        return sp.S(0) if frame < 0 else sum(self.path[frame], sp.S(0))

    def unit_dot(self, a, b):
        (fa, ax), (fb, bx) = a, b
        d = self.theta(fa) - self.theta(fb)
        if ax == bx:
            return sp.cos(d)
        return sp.sin(d) if ax == "x" else -sp.sin(d)

    def dot(self, v: PlanarVector, w: PlanarVector) -> sp.Expr:
        out = sp.S(0)
        for ka, ca in v.terms.items():
            for kb, cb in w.terms.items():
                out += ca * cb * self.unit_dot(ka, kb)
        return out

    def ground(self, v: PlanarVector):
        """Ground-axes components (x, y) of v."""
        return (self.dot(v, PlanarVector({(-1, "x"): 1})),
                self.dot(v, PlanarVector({(-1, "y"): 1})))


# ----------------------------------------------------------------------------------------
# Kane's equations
# ----------------------------------------------------------------------------------------
ROD_KINDS = ("gravity", "centrifugal", "coriolis", "euler", "applied", "spring", "damper")
# the kinds of a section acceleration (see _split_acceleration)
ACC_KINDS = ("inertia", "centrifugal", "coriolis", "euler")


@dataclass
class RodInfo:
    body: object
    index: int
    family: ModeFamily
    u: list                 # axial coordinate names
    v: list                 # transverse coordinate names (empty for axial rods)
    angle: str              # prescribed angle coordinate name
    ancestors: list         # rod indices from the ground rod to the parent


@dataclass
class RodEquations:
    """Explicit Kane's equations of a rod model: M (dict (r, s) -> expr, r <= s), forcing by
    kind (kind -> n expressions), energies and body states, all SymPy."""
    model: ModelDescription
    topology: Topology
    rods: list
    coordinates: list
    kinds: tuple
    mass_matrix: dict
    forcing: dict
    energy: tuple                      # kinetic, gravity potential, strain energy (J)
    body_states: list                  # per rod: (pos[3], R[9], vel[6], acc[6]) ground axes
    prescribed: list                   # (coordinate name, law) of the rotations
    intermediates: dict                # named locals: W_<rod>, Wd_<rod> (frame rate and
                                       # acceleration, rad/s, rad/s^2) and tip_<U|Ud|..>_<rod>
                                       # = sum_a phi_a(1) q_a (tip field values, m, m/s, m/s^2)
    parameters: list = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.coordinates)


def tip_symbol(rod: str, key: str) -> sp.Symbol:
    """Named local for a rod's field value at its tip: U, Ud, Udd (axial displacement, rate,
    acceleration), V, Vd, Vdd (transverse)."""
    return sp.Symbol(f"tip_{key}_{rod}", real=True)


def frame_rate_symbols(rod: str) -> tuple:
    """Named locals for a rod frame's absolute rate W_<rod> (rad/s) and acceleration
    Wd_<rod> (rad/s^2)."""
    return sp.Symbol(f"W_{rod}", real=True), sp.Symbol(f"Wd_{rod}", real=True)


def is_rod_model(model: ModelDescription) -> bool:
    return any(b.elastic is not None for b in model.bodies)


def _integrate(expr, rod: RodInfo, length, q_of):
    """int_0^l expr dx for a polynomial in x, the own fields (U.., V..) and the test functions
    (Phi, Psi, which stand for phi_i of the mode being tested; ``q_of`` maps them).

    Field factors expand in the rod's modes, so every monomial becomes an exact mode integral.
    ``q_of[name]`` gives, for a field symbol, the list of coefficient symbols (coordinates,
    rates or accelerations) and, for Phi/Psi, the tested mode's position ``("mode", a)``.
    """
    fam = rod.family
    # the terms are summed once at the end: adding them one at a time re-flattens and
    # re-sorts the growing sum each time (quadratic; 86 of 90 s of a 100-DOF chain's
    # derivation under the profiler)
    out = []
    for term in sp.Add.make_args(sp.expand(expr)):
        xpow, facs, coeff = 0, [], sp.S(1)
        for base, e in term.as_powers_dict().items():
            if base == XS:
                xpow = int(e)
            elif base in _FIELD_SET:
                facs += [base] * int(e)
            else:
                coeff *= base ** e
        if xpow + len(facs) > 2:
            raise AssertionError(f"integrand of degree > 2 in x and fields: {term}")
        if not facs:
            out.append(coeff * length ** (xpow + 1) / (xpow + 1))
        elif len(facs) == 1:
            moment = fam.P if xpow == 0 else fam.X
            for a, c in q_of[facs[0]]:
                out.append(coeff * length ** (xpow + 1) * moment[a] * c)
        else:
            for a, ca in q_of[facs[0]]:
                for b, cb in q_of[facs[1]]:
                    if fam.N[a][b] != 0:
                        out.append(coeff * length * fam.N[a][b] * ca * cb)
    return sp.Add(*out)


def _rod_tree(model: ModelDescription) -> list:
    """The rods in parent-first order with their mode families, coordinates and ancestors."""
    index = {b.name: k for k, b in enumerate(model.bodies)}
    rods = []
    for k, b in enumerate(model.bodies):
        anc = [] if b.parent == GROUND else rods[index[b.parent]].ancestors + [index[b.parent]]
        names = [d.name for d in b.dofs]
        kinds = [d.kind for d in b.dofs]
        rods.append(RodInfo(b, k, mode_family(b),
                            [n for n, kd in zip(names, kinds, strict=False) if kd == "u"],
                            [n for n, kd in zip(names, kinds, strict=False) if kd == "v"],
                            names[0], anc))
    return rods


def _named_locals(rods: list, paths: list, sym: dict) -> dict:
    """The frame rates W_<rod> (rad/s) and accelerations Wd_<rod> (rad/s^2) as sums of the
    prescribed rates along the path from the ground, then the tip field values
    tip_<U|Ud|Udd|V|Vd|Vdd>_<rod> = sum_a phi_a(1) q_a (m, m/s, m/s^2)."""
    intermediates = {}
    for r, path in zip(rods, paths, strict=False):
        W_r, WD_r = frame_rate_symbols(r.body.name)
        intermediates[W_r] = sum((coordinate_symbols(j.angle)[1] for j in path), sp.S(0))
        intermediates[WD_r] = sum((coordinate_symbols(j.angle)[2] for j in path), sp.S(0))
    for r in rods:
        tip = r.family.tip
        for key, names in (("U", r.u), ("V", r.v)):
            for suffix, which in (("", 0), ("d", 1), ("dd", 2)):
                intermediates[tip_symbol(r.body.name, key + suffix)] = sum(
                    (tip[a] * sym[c][which] for a, c in enumerate(names)), sp.S(0))
    return intermediates


def _section_vector(r: RodInfo, comps, at_tip: bool) -> PlanarVector:
    """Rod-axes components of a generic section's relative velocity or acceleration as a vector
    of rod r's frame, at a generic section x or at the tip (x = l, fields = tip values)."""
    rod = r.body.elastic
    W_r, WD_r = frame_rate_symbols(r.body.name)
    sub = {W: W_r, WD: WD_r, SOFF: rod.offset}
    if at_tip:   # tip values as named locals: keeps every expression short
        for key in FIELD:
            sub[FIELD[key]] = tip_symbol(r.body.name, key)
        sub[XS] = rod.length
    return PlanarVector({(r.index, "x"): comps[0].xreplace(sub),
                         (r.index, "y"): comps[1].xreplace(sub)})


def _acceleration_kind(a_parts, kind: str) -> tuple:
    """The rod-axes components of one kind of the relative section acceleration."""
    return tuple(a_parts[i][kind] for i in range(2))


@dataclass
class _BasePoint:
    """Kinematics of a rod's base point (its parent's deformed tip, or its ground location):
    position (m), velocity (m/s), acceleration by kind (m/s^2) and the partial velocities of
    the upstream coordinates (coordinate -> PlanarVector, dimensionless)."""
    pos: PlanarVector
    vel: PlanarVector
    acc: dict
    partials: dict


def _base_point_kinematics(rods: list, v_rel, a_parts) -> list:
    """Base-point kinematics of every rod, carried from the ground along the tree."""
    base = []
    for r in rods:
        b = r.body
        if b.parent == GROUND:
            loc = b.location
            base.append(_BasePoint(PlanarVector({(-1, "x"): loc[0], (-1, "y"): loc[1]}),
                                   PlanarVector(), {kd: PlanarVector() for kd in ACC_KINDS}, {}))
            continue
        p = rods[r.ancestors[-1]]
        prod, pb = p.body.elastic, base[p.index]
        tipU, tipV = tip_symbol(p.body.name, "U"), tip_symbol(p.body.name, "V")
        pos = pb.pos + PlanarVector(
            {(p.index, "x"): prod.offset + prod.length + tipU, (p.index, "y"): tipV})
        vel = pb.vel + _section_vector(p, v_rel, True)
        acc = {kd: pb.acc[kd] + _section_vector(p, _acceleration_kind(a_parts, kd), True)
               for kd in ACC_KINDS}
        partials = dict(pb.partials)
        for a, c in enumerate(p.u):
            partials[c] = PlanarVector({(p.index, "x"): p.family.tip[a]})
        for a, c in enumerate(p.v):
            partials[c] = PlanarVector({(p.index, "y"): p.family.tip[a]})
        base.append(_BasePoint(pos, vel, acc, partials))
    return base


@dataclass
class _RodProjection:
    """The Galerkin projection on one rod: its own modes (coordinate, axis, mode position), the
    mode expansions of its field symbols, the partial velocities of a generic section and the
    participating coordinates in equation order."""
    info: RodInfo
    own: list
    q_of: dict
    partials: dict
    coordinates: list

    def integrate(self, expr, tested=None):
        """int_0^l expr dx, with Phi/Psi standing for the shape of the own mode ``tested``."""
        qo = dict(self.q_of)
        if tested is not None:
            qo[PHI if tested[1] == "x" else PSI] = [(tested[2], sp.S(1))]
        return _integrate(expr, self.info, self.info.body.elastic.length, qo)

    def own_mode(self, c):
        """The own-mode entry of coordinate c, None for an upstream coordinate."""
        for item in self.own:
            if item[0] == c:
                return item
        return None


def _rod_projection(r: RodInfo, base: _BasePoint, sym: dict, cidx: dict) -> _RodProjection:
    """Own modes, field expansions and section partial velocities of rod r."""
    own = [(c, "x", a) for a, c in enumerate(r.u)] + [(c, "y", a) for a, c in enumerate(r.v)]
    # coefficient expansions of the own field symbols
    q_of = {FIELD["U"]: [(a, sym[c][0]) for a, c in enumerate(r.u)],
            FIELD["Ud"]: [(a, sym[c][1]) for a, c in enumerate(r.u)],
            FIELD["Udd"]: [(a, sym[c][2]) for a, c in enumerate(r.u)],
            FIELD["V"]: [(a, sym[c][0]) for a, c in enumerate(r.v)],
            FIELD["Vd"]: [(a, sym[c][1]) for a, c in enumerate(r.v)],
            FIELD["Vdd"]: [(a, sym[c][2]) for a, c in enumerate(r.v)]}
    # partial velocity of each participating coordinate at a generic section
    partials = dict(base.partials)
    for c, ax, _a in own:
        partials[c] = PlanarVector({(r.index, ax): PHI if ax == "x" else PSI})
    return _RodProjection(r, own, q_of, partials, sorted(partials, key=lambda c: cidx[c]))


def _add_rod_mass_matrix(M: dict, proj: _RodProjection, angles: _Angles, cidx: dict):
    """Add one rod's M_rs = int mu v^r . v^s dx (kg) to the upper triangle of M."""
    r = proj.info
    mu, length = r.body.elastic.mass_per_length, r.body.elastic.length
    part_list = proj.coordinates
    for i_r, cr in enumerate(part_list):
        for cs in part_list[i_r:]:
            mr, ms = proj.own_mode(cr), proj.own_mode(cs)
            integrand = mu * angles.dot(proj.partials[cr], proj.partials[cs])
            if integrand == 0:
                continue
            if mr and ms:
                # both own: int mu phi_a phi_b = mu l N_ab (same axis), 0 across axes
                val = mu * length * r.family.N[mr[2]][ms[2]] if mr[1] == ms[1] else sp.S(0)
            elif mr or ms:
                m_own = mr or ms
                val = proj.integrate(integrand, m_own)
            else:
                val = integrand * length
            if val != 0:
                key = (cidx[cr], cidx[cs])
                M[key] = M.get(key, sp.S(0)) + val


def _section_motion(r: RodInfo, base: _BasePoint, v_rel, a_parts) -> tuple:
    """Absolute acceleration of a generic section by velocity kind (centrifugal, coriolis,
    euler; m/s^2, without q'') and its absolute velocity (m/s)."""
    rel_parts = {kd: _section_vector(r, _acceleration_kind(a_parts, kd), False)
                 for kd in ("centrifugal", "coriolis", "euler")}
    acc_kind = {kd: base.acc[kd] + rel_parts[kd] for kd in rel_parts}
    v_abs = base.vel + _section_vector(r, v_rel, False)
    return acc_kind, v_abs


def _force_densities(rod, acc_kind: dict, v_abs: PlanarVector, effects: set, g_vec) -> list:
    """The distributed forces on the rod's sections by kind (N/m): inertia -mu a of the
    velocity kinds, damping -mu beta v, gravity mu g (``g_vec`` None without gravity)."""
    mu = rod.mass_per_length
    active = []
    for kd in ("centrifugal", "coriolis", "euler"):
        if kd not in ("centrifugal", "coriolis") or kd in effects:
            active.append((kd, acc_kind[kd].scale(-mu)))
    if "viscous_damping" in effects and rod.damping != 0:
        active.append(("damper", v_abs.scale(-mu * rod.damping)))
    if g_vec is not None:
        active.append(("gravity", g_vec.scale(mu)))
    return active


def _add_distributed_forces(forcing: dict, proj: _RodProjection, active: list,
                            angles: _Angles, cidx: dict):
    """Add the generalized forces int f . v^r dx (N) of one rod's force densities f."""
    # Upstream coordinates move the whole rod rigidly (partial velocity T_a e^j, uniform
    # over the rod): their forces are T_a times a resultant of this rod, computed once per
    # direction e^j. Own coordinates are tested with their mode shape.
    resultant = {}
    for cr in proj.coordinates:
        m_own = proj.own_mode(cr)
        if m_own is None:
            ((unit, coeff),) = proj.partials[cr].terms.items()
            for kd, field_vec in active:
                if (kd, unit) not in resultant:
                    resultant[(kd, unit)] = proj.integrate(
                        angles.dot(field_vec, PlanarVector({unit: 1})))
                forcing[kd][cidx[cr]] += coeff * resultant[(kd, unit)]
        else:
            for kd, field_vec in active:
                forcing[kd][cidx[cr]] += proj.integrate(angles.dot(field_vec, proj.partials[cr]),
                                                        m_own)


def _add_elastic_forces(spring: list, r: RodInfo, sym: dict, cidx: dict) -> sp.Expr:
    """Add one rod's elastic forces -dU/dq (N) to ``spring``; returns its strain energy
    U = 1/2 EA int u'^2 dx (+ transverse) (J), from the exact mode integrals."""
    rod, length = r.body.elastic, r.body.elastic.length
    strain = sp.S(0)
    for names, stiff in ((r.u, rod.young * rod.area), (r.v, rod.transverse_stiffness)):
        for a, ca in enumerate(names):
            for b, cb in enumerate(names):
                d = r.family.D[a][b]
                if d != 0:
                    spring[cidx[ca]] += -stiff * d / length * sym[cb][0]
                    strain += stiff * d / length * sym[ca][0] * sym[cb][0] / 2
    return strain


def _gravity_potential(proj: _RodProjection, base: _BasePoint, angles: _Angles,
                       g_vec: PlanarVector) -> sp.Expr:
    """Gravity potential -int mu g . r dx (J) of one rod relative to the ground origin."""
    r = proj.info
    rod = r.body.elastic
    pos = base.pos + PlanarVector({(r.index, "x"): SOFF + XS + FIELD["U"],
                                   (r.index, "y"): FIELD["V"]}).map(
        lambda e: e.xreplace({SOFF: rod.offset}))
    return proj.integrate(-rod.mass_per_length * angles.dot(g_vec, pos))


def _add_load_forces(applied: list, model: ModelDescription, rods: list, base: list,
                     angles: _Angles, cidx: dict):
    """Add the generalized forces F . v^r(section) (N) of the point loads, force w(t) times a
    direction at a section."""
    by_name = {r.body.name: r for r in rods}
    for i_in, ld in enumerate(model.loads):
        r = by_name[ld.body]
        rod = r.body.elastic
        w = sp.Symbol(f"inputs[{i_in}]", real=True)
        frame = r.index if ld.frame == "body" else -1
        F = PlanarVector({(frame, "x"): w * ld.direction[0], (frame, "y"): w * ld.direction[1]})
        xi = sp.nsimplify(sp.sympify(ld.point[0]) / rod.length)
        for c, vec in base[r.index].partials.items():
            applied[cidx[c]] += angles.dot(F, vec)
        for ax, names in (("x", r.u), ("y", r.v)):
            for a, c in enumerate(names):
                phi = r.family.shape(r.family.indices[a], xi)
                applied[cidx[c]] += phi * angles.dot(F, PlanarVector({(r.index, ax): 1}))


def _body_states(rods: list, base: list, angles: _Angles) -> list:
    """Per rod frame, in ground axes: base position (m), rotation matrix R (row-major),
    velocity (angular rad/s, linear m/s) and acceleration (rad/s^2, m/s^2)."""
    states = []
    for r in rods:
        th = angles.theta(r.index)
        pb = base[r.index]
        px, py = angles.ground(pb.pos)
        vx, vy = angles.ground(pb.vel)
        acc_all = pb.acc["inertia"] + pb.acc["centrifugal"] + pb.acc["coriolis"] + pb.acc["euler"]
        ax_, ay_ = angles.ground(acc_all)
        c, s = sp.cos(th), sp.sin(th)
        z = sp.S(0)
        root = rods[(r.ancestors or [r.index])[0]].body       # the rod on the ground
        W_r, WD_r = frame_rate_symbols(r.body.name)
        states.append(([px, py, sp.sympify(root.location[2])],
                       [c, -s, z, s, c, z, z, z, sp.S(1)],
                       [z, z, W_r, vx, vy, z],
                       [z, z, WD_r, ax_, ay_, z]))
    return states


def derive_rods(model: ModelDescription) -> RodEquations:
    """Kane's equations of a validated rod model (bodies in parent-first order)."""
    topo = build_topology(model)
    effects = set(model.effects)
    v_rel, a_rel = section_kinematics()
    a_parts = [_split_acceleration(c) for c in a_rel]
    rods = _rod_tree(model)
    # the rods from the ground to each rod, whose prescribed angles, rates and accelerations
    # add up to its frame's absolute angle, rate W_<rod> and acceleration Wd_<rod>
    paths = [[rods[j] for j in r.ancestors + [r.index]] for r in rods]
    angles = _Angles([[coordinate_symbols(j.angle)[0] for j in path] for path in paths])
    coords = [d.name for b in model.bodies for d in b.dofs if d.prescribed is None]
    n = len(coords)
    cidx = {c: i for i, c in enumerate(coords)}
    sym = {c: coordinate_symbols(c) for c in coords}
    intermediates = _named_locals(rods, paths, sym)
    base = _base_point_kinematics(rods, v_rel, a_parts)

    M = {}
    forcing = {kd: [sp.S(0)] * n for kd in ROD_KINDS}
    kinetic = gravity_pot = strain = sp.S(0)
    use_gravity = "gravity" in effects and any(g != 0 for g in model.gravity[:2])
    g_vec = (PlanarVector({(-1, "x"): model.gravity[0], (-1, "y"): model.gravity[1]})
             if use_gravity else None)
    for r in rods:
        proj = _rod_projection(r, base[r.index], sym, cidx)
        _add_rod_mass_matrix(M, proj, angles, cidx)
        # inertia forces by kind: -int mu a . v^r dx, a = a_base + a_rel (without q'')
        acc_kind, v_abs = _section_motion(r, base[r.index], v_rel, a_parts)
        active = _force_densities(r.body.elastic, acc_kind, v_abs, effects, g_vec)
        _add_distributed_forces(forcing, proj, active, angles, cidx)
        strain += _add_elastic_forces(forcing["spring"], r, sym, cidx)
        # energies relative to the ground
        kinetic += proj.integrate(r.body.elastic.mass_per_length * angles.dot(v_abs, v_abs) / 2)
        if use_gravity:
            gravity_pot += _gravity_potential(proj, base[r.index], angles, g_vec)
    _add_load_forces(forcing["applied"], model, rods, base, angles, cidx)
    states = _body_states(rods, base, angles)

    kinds = tuple(kd for kd in ROD_KINDS if any(e != 0 for e in forcing[kd]))
    forcing = {kd: forcing[kd] for kd in kinds}
    M = {k: sp.expand(v) for k, v in M.items() if sp.expand(v) != 0}
    prescribed = [(b.dofs[0].name, b.dofs[0].prescribed) for b in model.bodies]
    return RodEquations(model, topo, rods, coords, kinds, M, forcing,
                        (kinetic, gravity_pot, strain), states,
                        prescribed, intermediates, parameters=list(model.parameters))


# ----------------------------------------------------------------------------------------
# Run-time helpers: section displacement from the modal coordinates
# ----------------------------------------------------------------------------------------
def rod_metadata(eqs: RodEquations) -> dict:
    """What the runtime needs to evaluate sections: per rod the family, its mode numbers,
    length and offset expressions, coordinate names."""
    out = {}
    for r in eqs.rods:
        rod = r.body.elastic
        out[r.body.name] = {"family": r.family.name, "indices": list(r.family.indices),
                            "length": str(rod.length), "offset": str(rod.offset),
                            "fields": rod.fields, "u": list(r.u), "v": list(r.v),
                            "angle": r.angle}
    return out
