"""Finite-segment models of flexible beams (seed 000, first note; Huston 1981).

A beam of length L is cut into N rigid segments of length l = L/N. Segment k is a body whose
frame has its origin at the segment's proximal end and its x axis along the beam; its mass
centre is at the middle, [l/2, 0, 0]. Segment k is jointed to segment k-1 at k-1's distal end
and the joint springs carry the flexibility of the length l of beam that straddles the joint
(half of each neighbouring segment):

    bending  k_b = EI / l   (N m/rad, rotation about y: bending in the x-z plane; about z for EI_z)
    torsion  k_t = GJ / l   (N m/rad, rotation about x)
    extension k_a = EA / l  (N/m, translation along x)

A supported end carries only half a segment of beam, so its restrained directions get springs
of twice that stiffness (2 EI/l, 2 GJ/l, 2 EA/l); its released directions get none. With this
rule the clamped-free beam converges as N^-2 (with EI/l at the wall it converges only as N^-1);
the free-free beam converges as N^-4.

Every number is a model parameter with a unit, so a built model can be evaluated at other
values without recompiling: ``L`` (m), ``mu`` (mass per length, kg/m), ``EI`` (N m^2), and
when given ``EI_z`` (N m^2), ``GJ`` (N m^2), ``EA`` (N), ``r_g`` (radius of gyration of the
cross-section about a bending axis, m: adds the section's rotary inertia, r_g = d/4 for a
solid circle; without it the segments are slender rods, the Euler-Bernoulli limit) and
``eta`` (Kelvin-Voigt loss time, s: every joint spring k gets a damper c = eta k, so mode n
has damping ratio eta w_n / 2). The segment length is the expression ``L/N``.

Segment mass m = mu L/N; inertia about its centre (body axes) diag(2 m r_g^2,
m (l^2/12 + r_g^2), m (l^2/12 + r_g^2)).

End conditions (``ends = "<root>-<tip>"``): each end is ``free``, ``pinned``, ``clamped`` or
``guided`` (rotation held, transverse translation free). The root end (x = 0) is the joint of
segment 1 to ground:

    ======== =============================================== =================================
    root     plane (x-z) joint to ground                      3D joint to ground
    ======== =============================================== =================================
    free     tx, tz, ry, no springs (3 rigid-body modes)      tx, ty, tz, rx, ry, rz (6 modes)
    pinned   ry, no spring (tx with 2EA/l if EA)              ry, rz free; rx with 2GJ/l
    clamped  ry with 2EI/l (tx with 2EA/l if EA)              rx, ry, rz with springs
    guided   tz free, ry with 2EI/l                           ty, tz free, rotations sprung
    ======== =============================================== =================================

A tree cannot close a loop, so a support at the tip (x = L) is not part of the returned
:class:`~kanegen.Model` (whose tip is free): it is applied in the linear analysis by
:func:`beam_linearize`, which reads the end conditions from the compiled model's description,
imposes the tip's held transverse translations as exact linear constraints (null-space
projection) and adds the tip's half-segment springs to ground: 2 EA/l on its axial
displacement, 2 EI/l (2 GJ/l) on the last segment's absolute bending (torsion) angles.
Nonlinear simulation of a model with a supported tip is not available; the tip is free there.

``plane=True`` (default) keeps the beam in the x-z plane (bending about y only, plus axial
motion); ``plane=False`` gives 3D segments (bending about y and z; torsion about x when GJ is
given, which needs ``radius_of_gyration`` for the axial inertia). Forces (N, input channels)
can be applied along z (or y) at segment ends for frequency responses (``forces``).

:func:`add_beam` adds a beam to an existing model (e.g. the branches of a tree of beams, each
with its own prefixed parameters), :func:`circular_section` turns a diameter, E and density
into the section properties, :func:`beam_frequencies` sorts modes into rigid-body, bending
(x-z, x-y), torsion and axial families, and :func:`similar_beam_parameters` and
:func:`scale_beam_stiffness` implement the seed's scaling law (Eq. 14-16).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..linear import LinearModel
from ..model.builder import Model

END_KINDS = ("free", "pinned", "clamped", "guided")
FAMILIES = ("axial", "bending_xz", "bending_xy", "torsion")
_FAMILY_OF_SUFFIX = {"tx": "axial", "tz": "bending_xz", "ry": "bending_xz", "ty": "bending_xy",
                     "rz": "bending_xy", "rx": "torsion"}
_MARKER = re.compile(r"finite-segment beam '(\w*)': (\d+) segments, prefix '(\w*)', ends "
                     r"(\w+)-(\w+), (plane|3D)")


def circular_section(diameter, E, density, shear_modulus=None, poisson=0.33, inner_diameter=0.0):
    """Section properties of a solid (or hollow) circular rod, as keyword arguments for
    :func:`finite_segment_beam`: mass_per_length (kg/m), EI (N m^2), EA (N), GJ (N m^2) and
    radius_of_gyration (m, about a diameter).

    diameter, inner_diameter in m; E (Young's modulus) and shear_modulus in Pa (default
    G = E / (2 (1 + poisson))); density in kg/m^3.
    """
    d, di = float(diameter), float(inner_diameter)
    if not d > di >= 0.0:
        raise ValueError("need diameter > inner_diameter >= 0 (m)")
    G = E / (2.0 * (1.0 + poisson)) if shear_modulus is None else shear_modulus
    A = math.pi * (d ** 2 - di ** 2) / 4.0
    I = math.pi * (d ** 4 - di ** 4) / 64.0
    return {"mass_per_length": density * A, "EI": E * I, "EA": E * A, "GJ": G * 2.0 * I,
            "radius_of_gyration": math.sqrt(I / A)}


def _end(kind, where):
    if kind not in END_KINDS:
        raise ValueError(f"unknown {where} end condition {kind!r}; expected one of "
                         f"{', '.join(END_KINDS)}")
    return kind


def parse_ends(ends):
    """'free-free' -> ('free', 'free'); also accepts a (root, tip) pair."""
    parts = tuple(ends.split("-")) if isinstance(ends, str) else tuple(ends)
    if len(parts) != 2:
        raise ValueError(f"ends must look like 'clamped-free' (root-tip), got {ends!r}")
    return _end(parts[0], "root"), _end(parts[1], "tip")


def add_beam(model: Model, n_segments: int, *, parent="ground", prefix="seg", param_prefix="",
             root="free", plane=True, location=(0, 0, 0), orientation=(0, 0, 0), EA=False,
             GJ=False, EI_z=False, radius_of_gyration=False, damping=False, forces=None):
    """Add the N segment bodies of one beam to ``model`` (a :class:`~kanegen.Model` whose
    parameters already hold ``{param_prefix}L``, ``mu``, ``EI`` and, when the matching flag is
    True, ``EA``, ``GJ``, ``EI_z``, ``r_g``, ``eta``). Bodies are ``{prefix}1`` ...
    ``{prefix}N``; segment 1 is jointed to ``parent`` at ``location`` (m, parent frame) with the
    joint frame turned by ``orientation`` (rad, x-y-z), supported as ``root``. Returns the name
    of the tip body. Use it to build trees of beams (a branch's root is usually ``clamped`` to
    a segment of its parent beam)."""
    N = int(n_segments)
    if N < 1:
        raise ValueError("a beam needs at least one segment")
    root = _end(root, "root")
    if not plane and GJ and not radius_of_gyration:
        raise ValueError("a 3D beam with torsion (GJ) needs radius_of_gyration for the "
                         "segments' axial inertia")
    P = param_prefix
    L, mu, EI = f"{P}L", f"{P}mu", f"{P}EI"
    EIz = f"{P}EI_z" if EI_z else EI
    ell = f"{L}/{N}"
    mass = f"{mu}*{L}/{N}"
    rg2 = f" + {P}r_g**2" if radius_of_gyration else ""
    trans = f"{mass}*(({ell})**2/12{rg2})"
    inertia = [f"{mass}*2*{P}r_g**2" if radius_of_gyration else 0, trans, trans]
    torsion = bool(GJ)                                   # sprung torsion at every joint
    spin = torsion or (not plane and bool(radius_of_gyration))   # free root may spin about x

    def dof(stiffness):
        spec = {"stiffness": stiffness}
        if damping and stiffness != 0:
            spec["damping"] = f"{P}eta*{stiffness}"
        return spec

    spring = {"ry": f"{EI}*{N}/{L}", "rz": f"{EIz}*{N}/{L}", "tx": f"{P}EA*{N}/{L}" if EA else 0,
              "rx": f"{P}GJ*{N}/{L}" if GJ else 0}
    half = {k: (f"2*{v}" if v != 0 else 0) for k, v in spring.items()}
    rot_dofs = (["rx"] if torsion else []) + (["ry"] if plane else ["ry", "rz"])
    trans_transverse = ["tz"] if plane else ["ty", "tz"]

    def root_dofs():
        """(dof list, stiffness per dof) of segment 1's joint for the root condition."""
        if root == "free":
            dl = ["tx"] + trans_transverse + (["rx"] if spin else []) + \
                 (["ry"] if plane else ["ry", "rz"])
            return dl, {d: 0 for d in dl}
        axial = ["tx"] if EA else []
        if root == "pinned":
            dl = axial + rot_dofs
            return dl, {d: (half[d] if d in ("tx", "rx") else 0) for d in dl}
        if root == "clamped":
            dl = axial + rot_dofs
            return dl, {d: half[d] for d in dl}
        dl = axial + trans_transverse + rot_dofs  # guided
        return dl, {d: (0 if d in ("ty", "tz") else half[d]) for d in dl}

    inner = (["tx"] if EA else []) + rot_dofs
    for k in range(1, N + 1):
        name = f"{prefix}{k}"
        if k == 1:
            dl, stiff = root_dofs()
            keys = {"location": list(location), "orientation": list(orientation)}
        else:
            dl, stiff = inner, {d: spring[d] for d in inner}
            keys = {"location": [ell, 0, 0]}
        springs = {f"{name}_{d}": dof(stiff[d]) for d in dl if stiff[d] != 0}
        if springs:
            keys["dof"] = springs
        model.add_body(name, parent=parent if k == 1 else f"{prefix}{k - 1}", joint="dofs",
                       dofs=dl, mass=mass, mass_centre=[f"{ell}/2", 0, 0], inertia=inertia,
                       **keys)
    for item in forces or ():
        where, direction = (item, "z") if not isinstance(item, (tuple, list)) else item
        seg = N if where == "tip" else int(where)
        if not 1 <= seg <= N:
            raise ValueError(f"force at segment {seg}: segments are 1..{N}")
        if direction not in ("y", "z") or (plane and direction != "z"):
            raise ValueError(f"force direction must be 'z'{'' if plane else ' or y'}, got "
                             f"{direction!r}")
        model.add_load(f"F_{prefix}{seg}_{direction}", f"{prefix}{seg}",
                       {"type": "constant", "value": 0.0}, point=(ell, 0, 0),
                       direction=direction, frame="ground")
    return f"{prefix}{N}"


def finite_segment_beam(n_segments, length, mass_per_length, EI, EA=None, GJ=None, EI_z=None,
                        radius_of_gyration=None, ends="free-free", plane=True, damping=None,
                        forces=None, name=None, prefix="seg") -> Model:
    """A finite-segment beam model (returns a :class:`kanegen.Model`; see the module doc).

    n_segments: N rigid segments; length: L (m); mass_per_length: mu (kg/m);
    EI: bending stiffness (N m^2; x-z plane, about y); EI_z: about z (3D; default EI);
    EA: axial stiffness (N; None: axially rigid); GJ: torsional stiffness (N m^2; None:
    torsionally rigid); radius_of_gyration: of the cross-section about a bending axis (m;
    None: slender segments, the Euler-Bernoulli limit); damping: Kelvin-Voigt loss time eta (s;
    joint dampers c = eta k; None: undamped); ends: "root-tip", each free | pinned | clamped |
    guided (a tip support is applied by :func:`beam_linearize`); plane: True for x-z motion
    only; forces: points for input forces (N) along z (or ("tip", "y")): segment numbers or
    "tip", applied at the segment's distal end.
    """
    N = int(n_segments)
    root, tip = parse_ends(ends)
    params = {"L": {"value": float(length), "unit": "m", "doc": "beam length"},
              "mu": {"value": float(mass_per_length), "unit": "kg/m", "doc": "mass per length"},
              "EI": {"value": float(EI), "unit": "N m^2",
                     "doc": "bending stiffness (x-z plane, about y)"}}
    if EI_z is not None and not plane:
        params["EI_z"] = {"value": float(EI_z), "unit": "N m^2", "doc": "bending stiffness about z"}
    if EA is not None:
        params["EA"] = {"value": float(EA), "unit": "N", "doc": "axial stiffness"}
    if GJ is not None:
        params["GJ"] = {"value": float(GJ), "unit": "N m^2", "doc": "torsional stiffness"}
    if radius_of_gyration:
        params["r_g"] = {"value": float(radius_of_gyration), "unit": "m",
                         "doc": "radius of gyration of the cross-section about a bending axis"}
    if damping is not None:
        params["eta"] = {"value": float(damping), "unit": "s",
                         "doc": "Kelvin-Voigt loss time: joint dampers c = eta k"}
    if plane and GJ is not None:
        raise ValueError("a plane beam has no torsion; drop GJ or use plane=False")
    name = name or f"beam{N}_{root}_{tip}"
    desc = (f"finite-segment beam '{name}': {N} segments, prefix '{prefix}', ends {root}-{tip}, "
            f"{'plane' if plane else '3D'}. Joint springs EI/l (bending), GJ/l (torsion), "
            f"EA/l (extension), l = L/{N}; half-segment springs 2k at supported ends."
            + (" The tip support is applied by kanegen.models.beams.beam_linearize "
               "(linear analysis only)." if tip != "free" else ""))
    m = Model(name, parameters=params, description=desc)
    add_beam(m, N, prefix=prefix, root=root, plane=plane, EA=EA is not None, GJ=GJ is not None,
             EI_z=EI_z is not None and not plane, radius_of_gyration=bool(radius_of_gyration),
             damping=damping is not None, forces=forces)
    return m


def beam_info(model) -> dict:
    """The beam facts written into a model's description by :func:`finite_segment_beam`:
    name, n_segments, prefix, root, tip, plane (bool). Raises ValueError if absent."""
    match = _MARKER.search(getattr(model, "description", "") or "")
    if not match:
        raise ValueError(f"model '{getattr(model, 'name', model)}' was not built by "
                         "finite_segment_beam (no beam description)")
    name, n, prefix, root, tip, kind = match.groups()
    return {"name": name, "n_segments": int(n), "prefix": prefix, "root": root, "tip": tip,
            "plane": kind == "plane"}


@dataclass
class ConstrainedLinearModel(LinearModel):
    """A linear model in independent coordinates y with q - q0 = T y (tip supports imposed).
    ``full`` is the unconstrained model; :meth:`expand` maps shapes back to q."""
    T: np.ndarray = None
    full: LinearModel = None

    def expand(self, y):
        return self.T @ np.asarray(y)


def point_jacobians(model, body, point, q0, p=None):
    """Velocity (3 x n, ground axes) of a point fixed in ``body`` (body axes, m) and angular
    velocity (3 x n) of the body, per unit generalized speed, at q0."""
    n = model.n
    Jv, Jw = np.empty((3, n)), np.empty((3, n))
    k = model.bodies.index(body)
    for i in range(n):
        u = np.zeros(n)
        u[i] = 1.0
        Jv[:, i] = model.body_point(body, point, q0, u, p=p)["velocity"]
        Jw[:, i] = model.body_states(q0, u, p=p)["angular_velocity"][k]
    return Jv, Jw


def beam_linearize(model, p=None, q0=None, tip=None):
    """Linear model of a compiled finite-segment beam with its tip support imposed.

    ``tip`` (free | pinned | clamped | guided) defaults to the end conditions in the model's
    description. pinned: the tip point's transverse translations are held (exact constraints)
    and its axial one by the tip's half-segment spring 2 EA/l to ground (held exactly when the
    beam has no EA); clamped: as pinned, and the last segment's absolute bending (and torsion)
    angles get the half-segment springs 2 EI/l (2 GJ/l) to ground; guided: only those
    rotational springs. Each added spring k gets a damper eta k when the beam has eta.
    Returns the :class:`~kanegen.linear.LinearModel` of ``model.linearize`` for a free tip,
    else a :class:`ConstrainedLinearModel`.
    """
    import scipy.linalg as sla
    info = beam_info(model)
    tip = _end(tip or info["tip"], "tip")
    q0 = np.zeros(model.n) if q0 is None else np.asarray(q0, dtype=float)
    lin = model.linearize(q0=q0, p=p)
    if tip == "free":
        return lin
    pv = model.param_vector(p)
    names = list(model.parameters)
    val = {k: pv[i] for i, k in enumerate(names)}
    N = info["n_segments"]
    ell = val["L"] / N
    body = f"{info['prefix']}{N}"
    Jv, Jw = point_jacobians(model, body, [ell, 0.0, 0.0], q0, pv)
    K, C = lin.K.copy(), lin.C.copy()
    if tip in ("clamped", "guided"):
        axes = [(1, "EI")] if info["plane"] else [(1, "EI"), (2, "EI_z" if "EI_z" in val else "EI")]
        if tip == "clamped" and "GJ" in val:
            axes.append((0, "GJ"))
        for axis, stiff in axes:
            g = Jw[axis]
            k = 2.0 * val[stiff] / ell
            K += k * np.outer(g, g)
            C += val.get("eta", 0.0) * k * np.outer(g, g)
    if tip in ("pinned", "clamped"):
        held = [2] if info["plane"] else [1, 2]       # transverse: exact (segments are rigid)
        if "EA" in val:   # axial: the tip's half segment of extension, 2 EA/l to ground
            g = Jv[0]
            k = 2.0 * val["EA"] / ell
            K += k * np.outer(g, g)
            C += val.get("eta", 0.0) * k * np.outer(g, g)
        else:
            held = [0] + held
        T = sla.null_space(Jv[held], rcond=1e-10)
    else:
        T = np.eye(model.n)
    return ConstrainedLinearModel(T.T @ lin.M @ T, T.T @ C @ T, T.T @ K @ T, T.T @ lin.B,
                                  lin.q0, [f"y{i + 1}" for i in range(T.shape[1])],
                                  list(lin.inputs), lin.name, T=T,
                                  full=LinearModel(lin.M, C, K, lin.B, lin.q0,
                                                   list(lin.coordinates), list(lin.inputs),
                                                   lin.name))


def coordinate_family(name: str) -> str:
    """Family of a beam coordinate from its suffix: tx axial, tz/ry bending_xz, ty/rz
    bending_xy, rx torsion."""
    fam = _FAMILY_OF_SUFFIX.get(name.rsplit("_", 1)[-1])
    if fam is None:
        raise ValueError(f"coordinate '{name}' is not a beam coordinate (suffix tx, ty, tz, rx, "
                         "ry or rz)")
    return fam


def beam_frequencies(lin, rigid_rel_tol=1e-6, cluster_rel_tol=1e-7) -> dict:
    """Natural frequencies (Hz, ascending) sorted by family: 'rigid' (count and values below
    rigid_rel_tol x the highest frequency), 'bending_xz', 'bending_xy', 'torsion', 'axial',
    and 'rigid_by_family' (family -> number of rigid-body modes moving in it: a free-free
    plane beam has axial 1, bending_xz 2, i.e. translation along x and z and rotation).

    A mode belongs to the family that holds its shape (the families decouple about the
    straight beam). Degenerate modes (round sections in 3D: equal x-z and x-y frequencies)
    are split within each cluster of equal frequencies, so each family gets its share.
    """
    f, phi = lin.undamped_modes()
    if isinstance(lin, ConstrainedLinearModel):
        phi, coords = lin.T @ phi, lin.full.coordinates
    else:
        coords = lin.coordinates
    fam = np.array([coordinate_family(c) for c in coords])
    out = {k: [] for k in ("rigid",) + FAMILIES}
    rigid = f < rigid_rel_tol * max(f.max(), 1e-300)
    out["rigid"] = list(f[rigid])
    by_family = {name: 0 for name in FAMILIES}
    if rigid.any():   # one cluster of zero frequencies: split it by family
        cl = phi[:, rigid]
        for name in FAMILIES:
            S = cl[fam == name]
            by_family[name] = int(np.sum(_family_weights(S.T @ S, cl.T @ cl) > 0.5))
    idx = np.flatnonzero(~rigid)
    i = 0
    while i < len(idx):
        j = i + 1
        while j < len(idx) and f[idx[j]] - f[idx[i]] <= cluster_rel_tol * f[idx[i]]:
            j += 1
        cl = phi[:, idx[i:j]]
        Gm = cl.T @ cl
        for name in FAMILIES:
            S = cl[fam == name]
            w = _family_weights(S.T @ S, Gm)
            out[name] += [float(np.mean(f[idx[i:j]]))] * int(np.sum(w > 0.5))
        i = j
    res = {k: np.array(v) for k, v in out.items()}
    res["rigid_by_family"] = by_family
    return res


def _family_weights(A, B):
    """Eigenvalues of A v = w B v: the share of a family in each mode of a cluster."""
    import scipy.linalg as sla
    return np.real(sla.eigh(0.5 * (A + A.T), 0.5 * (B + B.T), eigvals_only=True))


# -- the seed's scaling law (Eq. 14-16) --------------------------------------------------------
def scale_beam_stiffness(k, C_l, C_r, n=1, radial_power=4):
    """Seed Eq. 16: k_hat = C_r^radial_power / C_l^n * k (= xi k).

    For a geometrically similar beam (lengths x C_l, section radii x C_r, same material):
    a joint bending or torsion spring EI/l, GJ/l has radial_power 4 and n = 1; an extension
    spring EA/l has radial_power 2 and n = 1; a transverse (shear-type) spring 12 EI/l^3 has
    radial_power 4 and n = 3. The joint dampers c = eta k of a Kelvin-Voigt material scale
    the same way (eta is a material constant)."""
    return (C_r ** radial_power / C_l ** n) * np.asarray(k, dtype=float)


# parameter name -> (power of C_r, power of C_l) under geometric similarity, same material
SIMILARITY_POWERS = {"L": (0, 1), "mu": (2, 0), "EI": (4, 0), "EI_z": (4, 0), "GJ": (4, 0),
                     "EA": (2, 0), "r_g": (1, 0), "eta": (0, 0)}


def similar_beam_parameters(params: dict, C_l, C_r, prefix="") -> dict:
    """Parameters of the similar beam: L x C_l, section radii x C_r, same material, so
    mu x C_r^2, EI, EI_z, GJ x C_r^4, EA x C_r^2, r_g x C_r, eta unchanged. Then each joint
    spring EI/l scales by C_r^4/C_l (n = 1), each segment mass by C_r^2 C_l, each slender
    segment inertia m l^2/12 by C_r^2 C_l^3, and every bending frequency by C_r / C_l^2
    (exactly for slender segments; the section's rotary inertia m r_g^2 scales by C_r^4 C_l,
    so with r_g it is exact only when C_r = C_l)."""
    out = dict(params)
    for name, (pr, pl) in SIMILARITY_POWERS.items():
        key = prefix + name
        if key in out:
            out[key] = out[key] * C_r ** pr * C_l ** pl
    return out


def similarity_frequency_factor(C_l, C_r):
    """Bending frequency ratio of a similar beam: sqrt(xi / (mass factor C_r^2 C_l x C_l^2))
    = C_r / C_l^2."""
    return C_r / C_l ** 2
