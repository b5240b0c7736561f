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
the tree. Integrals over x reduce to the family's exact mode integrals (:class:`ModeFamily`),
so the Galerkin projection is a substitution, not numerical quadrature. The result is explicit:
each entry of M(q, t) and of each generalized-force kind as a SymPy expression
(:class:`RodEquations`), printed by :mod:`kanegen.codegen` into the same C/Cython kernels the
rigid-body models use.

Units: SI (m, kg, s, N); angles in rad; beta in 1/s.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp
from sympy.physics import mechanics as me

from ..model.description import GROUND, ModelDescription
from .kinematics import coordinate_symbols
from .topology import Topology, build_topology

# ----------------------------------------------------------------------------------------
# Mode families: shapes phi_i(xi) on xi = x / l in [0, 1] with exact integrals
# ----------------------------------------------------------------------------------------
FAMILY_DOC = {
    "sine": "sin((2i+1) pi xi / 2), i = 0..N-1: fixed-free eigenfunctions (seed, first rod)",
    "cosine_free": "cos(i pi xi), i = 0..N-1: free-free eigenfunctions (seed, rods 2..n)",
    "cosine_attached": "cos(i pi xi) - 1, i = 1..N: the free-free family with the base "
                       "displacement eliminated by the continuity constraint",
    "polynomial": "xi^i, i = 1..N: polynomials vanishing at the base",
    "polynomial_free": "xi^i, i = 0..N-1: polynomials with a free base",
}


@dataclass(frozen=True)
class ModeFamily:
    """Assumed-mode shapes of one rod. ``indices`` are the family's mode numbers i.

    Dimensionless integrals on [0, 1] (exact SymPy numbers): ``N[i][j] = int phi_i phi_j``,
    ``P[i] = int phi_i``, ``X[i] = int xi phi_i``, ``D[i][j] = int phi_i' phi_j'``,
    ``tip[i] = phi_i(1)``. On a rod of length l: int_0^l phi phi dx = l N, int phi dx = l P,
    int x phi dx = l^2 X, int phi' phi' dx = D / l.
    """
    name: str
    indices: tuple

    @property
    def n(self) -> int:
        return len(self.indices)

    def shape(self, i: int, xi) -> sp.Expr:
        """phi of mode number i at xi (SymPy)."""
        if self.name == "sine":
            return sp.sin((2 * i + 1) * sp.pi * xi / 2)
        if self.name == "cosine_free":
            return sp.cos(i * sp.pi * xi)
        if self.name == "cosine_attached":
            return sp.cos(i * sp.pi * xi) - 1
        return xi ** i

    def values(self, xi) -> np.ndarray:
        """phi_i(xi) for every mode (rows) at the points xi (numpy)."""
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        i = np.asarray(self.indices, dtype=float)[:, None]
        if self.name == "sine":
            return np.sin((2 * i + 1) * np.pi * xi / 2)
        if self.name == "cosine_free":
            return np.cos(i * np.pi * xi)
        if self.name == "cosine_attached":
            return np.cos(i * np.pi * xi) - 1
        return xi ** i

    def slopes(self, xi) -> np.ndarray:
        """d phi_i / d xi at the points xi (numpy)."""
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        i = np.asarray(self.indices, dtype=float)[:, None]
        if self.name == "sine":
            k = (2 * i + 1) * np.pi / 2
            return k * np.cos(k * xi)
        if self.name in ("cosine_free", "cosine_attached"):
            return -i * np.pi * np.sin(i * np.pi * xi)
        return np.where(i > 0, i * xi ** np.maximum(i - 1, 0), 0.0)

    @property
    def N(self):
        return _integrals(self.name, self.indices)[0]

    @property
    def P(self):
        return _integrals(self.name, self.indices)[1]

    @property
    def X(self):
        return _integrals(self.name, self.indices)[2]

    @property
    def D(self):
        return _integrals(self.name, self.indices)[3]

    @property
    def tip(self):
        return _integrals(self.name, self.indices)[4]


@lru_cache(maxsize=None)
def _integrals(name, indices):
    """Closed forms of the mode integrals (derivations in the comments)."""
    n = len(indices)
    S = sp.S
    N = [[S(0)] * n for _ in range(n)]
    D = [[S(0)] * n for _ in range(n)]
    P, X, tip = [S(0)] * n, [S(0)] * n, [S(0)] * n
    for a, i in enumerate(indices):
        if name == "sine":          # k = (2i+1) pi / 2: cos k = 0, sin k = (-1)^i
            k = (2 * i + 1) * sp.pi / 2
            N[a][a], D[a][a] = S.Half, k ** 2 / 2
            P[a], X[a], tip[a] = 1 / k, (-1) ** i / k ** 2, S((-1) ** i)
        elif name in ("cosine_free", "cosine_attached"):   # k = i pi
            k = i * sp.pi
            D[a][a] = k ** 2 / 2
            c_int = S(1) if i == 0 else S(0)                       # int cos(k xi)
            xc_int = S.Half if i == 0 else ((-1) ** i - 1) / k ** 2  # int xi cos(k xi)
            if name == "cosine_free":
                P[a], X[a], tip[a] = c_int, xc_int, S((-1) ** i)
            else:                                                  # cos - 1, i >= 1
                P[a], X[a], tip[a] = c_int - 1, xc_int - S.Half, S((-1) ** i - 1)
            for b, j in enumerate(indices):
                cc = (S(1) if i == j == 0 else S.Half if i == j else S(0))  # int cos cos
                if name == "cosine_free":
                    N[a][b] = cc
                else:   # int (cos_i - 1)(cos_j - 1) = cc - 0 - 0 + 1 (i, j >= 1)
                    N[a][b] = cc + 1
        else:                                                      # xi^i
            P[a], X[a], tip[a] = S(1) / (i + 1), S(1) / (i + 2), S(1)
            for b, j in enumerate(indices):
                N[a][b] = S(1) / (i + j + 1)
                D[a][b] = S(i * j) / (i + j - 1) if i and j else S(0)
    return N, P, X, D, tip


def mode_family(body) -> ModeFamily:
    """The mode family of a rod body from its ``shape`` and ``base`` settings."""
    rod = body.elastic
    on_ground = body.parent == GROUND
    free = rod.base == "free"
    name = {"seed": ("cosine_free" if free else "sine") if on_ground else "cosine_attached",
            "sine": "sine",
            "cosine": "cosine_free" if free else "cosine_attached",
            "polynomial": "polynomial_free" if free else "polynomial"}[rod.shape]
    start = 1 if name in ("cosine_attached", "polynomial") else 0
    return ModeFamily(name, tuple(range(start, start + rod.modes)))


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
    out = sp.S(0)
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
            out += coeff * length ** (xpow + 1) / (xpow + 1)
        elif len(facs) == 1:
            moment = fam.P if xpow == 0 else fam.X
            for a, c in q_of[facs[0]]:
                out += coeff * length ** (xpow + 1) * moment[a] * c
        else:
            for a, ca in q_of[facs[0]]:
                for b, cb in q_of[facs[1]]:
                    if fam.N[a][b] != 0:
                        out += coeff * length * fam.N[a][b] * ca * cb
    return out


def derive_rods(model: ModelDescription) -> RodEquations:
    """Kane's equations of a validated rod model (bodies in parent-first order)."""
    topo = build_topology(model)
    effects = set(model.effects)
    v_rel, a_rel = section_kinematics()
    a_parts = [_split_acceleration(c) for c in a_rel]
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
    # the rods from the ground to each rod, whose prescribed angles, rates and accelerations
    # add up to its frame's absolute angle, rate W_<rod> and acceleration Wd_<rod>
    paths = [[rods[j] for j in r.ancestors + [r.index]] for r in rods]
    angles = _Angles([[coordinate_symbols(j.angle)[0] for j in path] for path in paths])
    coords = [d.name for b in model.bodies for d in b.dofs if d.prescribed is None]
    n = len(coords)
    cidx = {c: i for i, c in enumerate(coords)}
    sym = {c: coordinate_symbols(c) for c in coords}
    # absolute rate and acceleration of each rod frame, as named locals W_<rod>, Wd_<rod>
    W_of = [sp.Symbol(f"W_{r.body.name}", real=True) for r in rods]
    WD_of = [sp.Symbol(f"Wd_{r.body.name}", real=True) for r in rods]
    intermediates = {}
    for r, path in zip(rods, paths, strict=False):
        intermediates[W_of[r.index]] = sum((coordinate_symbols(j.angle)[1] for j in path), sp.S(0))
        intermediates[WD_of[r.index]] = sum((coordinate_symbols(j.angle)[2] for j in path),
                                            sp.S(0))

    def rod_subs(r: RodInfo, at_tip: bool):
        """Substitutions of the generic section symbols for rod r (tip: x = l, fields = tip
        values)."""
        rod = r.body.elastic
        sub = {W: W_of[r.index], WD: WD_of[r.index], SOFF: rod.offset}
        if at_tip:   # tip values as named locals: keeps every expression short
            for key in FIELD:
                sub[FIELD[key]] = tip_symbol(r.body.name, key)
            sub[XS] = rod.length
        return sub

    for r in rods:
        tip = r.family.tip
        for key, names in (("U", r.u), ("V", r.v)):
            for suffix, which in (("", 0), ("d", 1), ("dd", 2)):
                intermediates[tip_symbol(r.body.name, key + suffix)] = sum(
                    (tip[a] * sym[c][which] for a, c in enumerate(names)), sp.S(0))

    def rel_vector(r, comps, at_tip):
        sub = rod_subs(r, at_tip)
        return PlanarVector({(r.index, "x"): comps[0].xreplace(sub),
                             (r.index, "y"): comps[1].xreplace(sub)})

    # base point of each rod: position, velocity, acceleration by kind, partial velocities
    base_pos, base_vel, base_acc = [], [], []
    base_partial = []            # per rod: {coordinate: PlanarVector}
    kinds_acc = ("inertia", "centrifugal", "coriolis", "euler")
    for r in rods:
        b = r.body
        if b.parent == GROUND:
            loc = b.location
            base_pos.append(PlanarVector({(-1, "x"): loc[0], (-1, "y"): loc[1]}))
            base_vel.append(PlanarVector())
            base_acc.append({kd: PlanarVector() for kd in kinds_acc})
            base_partial.append({})
            continue
        p = rods[index[b.parent]]
        prod = p.body.elastic
        tipU, tipV = tip_symbol(p.body.name, "U"), tip_symbol(p.body.name, "V")
        base_pos.append(base_pos[p.index] + PlanarVector(
            {(p.index, "x"): prod.offset + prod.length + tipU, (p.index, "y"): tipV}))
        base_vel.append(base_vel[p.index] + rel_vector(p, v_rel, True))
        base_acc.append({kd: base_acc[p.index][kd] + rel_vector(
            p, tuple(a_parts[i][kd] for i in range(2)), True) for kd in kinds_acc})
        partial = dict(base_partial[p.index])
        for a, c in enumerate(p.u):
            partial[c] = PlanarVector({(p.index, "x"): p.family.tip[a]})
        for a, c in enumerate(p.v):
            partial[c] = PlanarVector({(p.index, "y"): p.family.tip[a]})
        base_partial.append(partial)

    M = {}
    forcing = {kd: [sp.S(0)] * n for kd in ROD_KINDS}
    kinetic = gravity_pot = strain = sp.S(0)
    g_vec = PlanarVector({(-1, "x"): model.gravity[0], (-1, "y"): model.gravity[1]})
    use_gravity = "gravity" in effects and any(g != 0 for g in model.gravity[:2])

    for r in rods:
        rod = r.body.elastic
        mu, length = rod.mass_per_length, rod.length
        own = [(c, "x", a) for a, c in enumerate(r.u)] + [(c, "y", a) for a, c in enumerate(r.v)]
        # coefficient expansions of the own field symbols
        q_of = {FIELD["U"]: [(a, sym[c][0]) for a, c in enumerate(r.u)],
                FIELD["Ud"]: [(a, sym[c][1]) for a, c in enumerate(r.u)],
                FIELD["Udd"]: [(a, sym[c][2]) for a, c in enumerate(r.u)],
                FIELD["V"]: [(a, sym[c][0]) for a, c in enumerate(r.v)],
                FIELD["Vd"]: [(a, sym[c][1]) for a, c in enumerate(r.v)],
                FIELD["Vdd"]: [(a, sym[c][2]) for a, c in enumerate(r.v)]}
        # partial velocity of each participating coordinate at a generic section
        partials = {c: vec for c, vec in base_partial[r.index].items()}
        for c, ax, _a in own:
            partials[c] = PlanarVector({(r.index, ax): PHI if ax == "x" else PSI})

        # this rod's helpers, bound to this iteration's rod (used only within it)
        def integrate(expr, tested=None, q_of=q_of, r=r, length=length):
            qo = dict(q_of)
            if tested is not None:
                qo[PHI if tested[1] == "x" else PSI] = [(tested[2], sp.S(1))]
            return _integrate(expr, r, length, qo)

        def own_mode(c, own=own):
            for item in own:
                if item[0] == c:
                    return item
            return None

        # --- mass matrix: M_rs += int mu v^r . v^s dx
        part_list = sorted(partials, key=lambda c: cidx[c])
        for i_r, cr in enumerate(part_list):
            for cs in part_list[i_r:]:
                mr, ms = own_mode(cr), own_mode(cs)
                integrand = mu * angles.dot(partials[cr], partials[cs])
                if integrand == 0:
                    continue
                if mr and ms:
                    # both own: int mu phi_a phi_b = mu l N_ab (same axis), 0 across axes
                    val = mu * length * r.family.N[mr[2]][ms[2]] if mr[1] == ms[1] else sp.S(0)
                elif mr or ms:
                    m_own = mr or ms
                    val = integrate(integrand, m_own)
                else:
                    val = integrand * length
                if val != 0:
                    key = (cidx[cr], cidx[cs])
                    M[key] = M.get(key, sp.S(0)) + val

        # --- inertia forces by kind: -int mu a . v^r dx, a = a_base + a_rel (without q'')
        rel_parts = {kd: rel_vector(r, tuple(a_parts[i][kd] for i in range(2)), False)
                     for kd in ("centrifugal", "coriolis", "euler")}
        acc_kind = {kd: base_acc[r.index][kd] + rel_parts[kd] for kd in rel_parts}
        v_abs = base_vel[r.index] + rel_vector(r, v_rel, False)
        # Upstream coordinates move the whole rod rigidly (partial velocity T_a e^j, uniform
        # over the rod): their forces are T_a times a resultant of this rod, computed once per
        # direction e^j. Own coordinates are tested with their mode shape.
        active = []
        for kd in ("centrifugal", "coriolis", "euler"):
            if kd not in ("centrifugal", "coriolis") or kd in effects:
                active.append((kd, acc_kind[kd].scale(-mu)))
        if "viscous_damping" in effects and rod.damping != 0:
            active.append(("damper", v_abs.scale(-mu * rod.damping)))
        if use_gravity:
            active.append(("gravity", g_vec.scale(mu)))
        resultant = {}
        for cr in part_list:
            m_own = own_mode(cr)
            if m_own is None:
                ((unit, coeff),) = partials[cr].terms.items()
                for kd, field_vec in active:
                    if (kd, unit) not in resultant:
                        resultant[(kd, unit)] = integrate(
                            angles.dot(field_vec, PlanarVector({unit: 1})))
                    forcing[kd][cidx[cr]] += coeff * resultant[(kd, unit)]
            else:
                for kd, field_vec in active:
                    forcing[kd][cidx[cr]] += integrate(angles.dot(field_vec, partials[cr]),
                                                       m_own)
        # --- elastic strain: U = 1/2 EA int u'^2 dx (+ transverse), exact mode integrals
        for _fld, names, stiff in (("x", r.u, rod.young * rod.area), ("y", r.v,
                                                                     rod.transverse_stiffness)):
            for a, ca in enumerate(names):
                for b, cb in enumerate(names):
                    d = r.family.D[a][b]
                    if d != 0:
                        forcing["spring"][cidx[ca]] += -stiff * d / length * sym[cb][0]
                        strain += stiff * d / length * sym[ca][0] * sym[cb][0] / 2
        # --- energies relative to the ground
        kinetic += integrate(mu * angles.dot(v_abs, v_abs) / 2)
        if use_gravity:
            pos = base_pos[r.index] + PlanarVector({(r.index, "x"): SOFF + XS + FIELD["U"],
                                                    (r.index, "y"): FIELD["V"]}).map(
                lambda e, rod=rod: e.xreplace({SOFF: rod.offset}))
            gravity_pot += integrate(-mu * angles.dot(g_vec, pos))

    # --- loads: force w(t) * direction at a section, generalized force F . v^r(section)
    for i_in, ld in enumerate(model.loads):
        r = rods[index[ld.body]]
        rod = r.body.elastic
        w = sp.Symbol(f"inputs[{i_in}]", real=True)
        frame = r.index if ld.frame == "body" else -1
        F = PlanarVector({(frame, "x"): w * ld.direction[0], (frame, "y"): w * ld.direction[1]})
        xi = sp.nsimplify(sp.sympify(ld.point[0]) / rod.length)
        for c, vec in base_partial[r.index].items():
            forcing["applied"][cidx[c]] += angles.dot(F, vec)
        for ax, names in (("x", r.u), ("y", r.v)):
            for a, c in enumerate(names):
                phi = r.family.shape(r.family.indices[a], xi)
                forcing["applied"][cidx[c]] += phi * angles.dot(F, PlanarVector({(r.index, ax): 1}))

    # --- body states of the rod frames (ground axes)
    states = []
    for r in rods:
        th = angles.theta(r.index)
        px, py = angles.ground(base_pos[r.index])
        vx, vy = angles.ground(base_vel[r.index])
        acc_all = base_acc[r.index]["inertia"] + base_acc[r.index]["centrifugal"] + \
            base_acc[r.index]["coriolis"] + base_acc[r.index]["euler"]
        ax_, ay_ = angles.ground(acc_all)
        c, s = sp.cos(th), sp.sin(th)
        z = sp.S(0)
        root = rods[(r.ancestors or [r.index])[0]].body       # the rod on the ground
        states.append(([px, py, sp.sympify(root.location[2])],
                       [c, -s, z, s, c, z, z, z, sp.S(1)],
                       [z, z, W_of[r.index], vx, vy, z],
                       [z, z, WD_of[r.index], ax_, ay_, z]))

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
