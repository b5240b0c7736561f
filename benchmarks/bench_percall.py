#!/usr/bin/env python3
"""Per-call time of kanegen's compiled kernels against baselines measured in the same run.

    python3 benchmarks/bench_percall.py [--quick] [--sympy-limit SECONDS]

Models: N-link 3D pendulum chains (``kanegen.models.chain(n)``: uniform rods, spherical joints as
body-fixed x-y-z rotations, 3n DOF) for n = 1, 2, 3, 4, 8, 16, 32, 64 (n = 4 is the bundled
``chain4``; the plain-SymPy and PyDy baselines for n <= 4 only), and the 78-DOF seated human
``human13`` (13 bodies on six-DOF joints, linear joint springs and dampers).

Baselines (each optional; a missing package gives a "not installed" entry):

* plain SymPy: ``kanegen.derive.reference.kanes_method`` (SymPy's ``KanesMethod`` on the model built in
  global frames) + ``lambdify`` (numpy) of M and F, rhs = (u, solve(M, F)); the derivation runs
  under a time limit. Where it is over the limit, lambdify of the PyDy-style derivation below is
  timed instead (marked in the table).
* PyDy's Cython backend: ``generate_ode_function(..., generator='cython')`` on a ``KanesMethod``
  of the same chain built the usual PyDy way (``orient_body_fixed``, ``v2pt_theory``).
* Pinocchio, built from the same ModelDescription: one ``JointModelComposite`` per body of the
  body's primitives (RX/RY/RZ/PX/PY/PZ, or the unaligned kinds), placed at the joint's location
  and fixed orientation, the body's inertia on it -- the build with as many Pinocchio joints and
  bodies as kanegen has bodies. aba is timed bare (tau fixed) and with the joint laws
  (tau = -k (q - rest) - c v by numpy in the same Python call); the old build (one 1-DOF joint
  per coordinate, massless intermediate bodies) is timed beside it for comparison.
* MuJoCo, from an MJCF text generated from the same ModelDescription: nested bodies in
  depth-first order, one hinge/slide joint per DOF in order (MuJoCo applies a body's joints one
  after the other in the moving frame: body-fixed sequences), the inertia as ``<inertial pos
  mass fullinertia>``, the joint springs and dampers as joint ``stiffness``/``springref`` and
  ``damping`` (so its passive forces are the same joint laws), no geoms, the constraint,
  contact, actuation and sensor stages disabled. ``mj_forward`` on a prepared MjData; beside it
  ``mj_fwdPosition + mj_fwdVelocity`` (M factorised, bias and passive forces: MuJoCo's M + F).

Before timing, each peer is checked against kanegen on a random state (q rotations +-1 rad,
translations +-2 cm, u +-1, t = 0): M (crba, mj_fullM), the bias forces with the joint laws
excluded (-(gravity + velocity terms of F) against nonLinearEffects and qfrc_bias), the joint
laws (spring + damper terms against MuJoCo's qfrc_passive) and qdd (rhs against aba, qacc).

Every number is the best of several repeats of a loop of >= 0.2 s (--quick: 0.05 s) of one
Python call, as wall time and as thread CPU time (time.thread_time) of the same loops; the
machine is small and shared, so read the ratios (same run, taken on CPU time) rather than the
absolute times. BLAS threads are limited to one.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import gc  # noqa: E402
import itertools  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import kanegen  # noqa: E402
from kanegen.model import read_model, to_toml  # noqa: E402
from kanegen.models import chain, model_path  # noqa: E402

US = 1e6
CHAINS = (1, 2, 3, 4, 8, 16, 32, 64)   # kanegen, Pinocchio, MuJoCo
BASELINE_CHAINS = (1, 2, 3, 4)          # lambdify, PyDy
BUNDLED_CHAIN = 4                       # chain(4) is the bundled chain4: load that


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
class Timed(float):
    """A per-call wall time (s) carrying the thread CPU time (s) of the same loops as ``cpu``;
    sums keep both."""
    def __new__(cls, wall, cpu):
        obj = super().__new__(cls, wall)
        obj.cpu = cpu
        return obj

    def __add__(self, other):
        return Timed(float(self) + float(other), self.cpu + getattr(other, "cpu", float(other)))

    __radd__ = __add__


def per_call(f, min_time, repeats):
    """Best time of one call of f (s, a Timed: wall, and thread CPU as .cpu): loops of >= min_time
    s wall, best of ``repeats`` (each clock's best), the garbage collector off as in timeit."""
    def loop(number):
        it = itertools.repeat(None, number)
        gc_was = gc.isenabled()
        gc.disable()
        try:
            w0, c0 = time.perf_counter(), time.thread_time()
            for _ in it:
                f()
            return time.perf_counter() - w0, time.thread_time() - c0
        finally:
            if gc_was:
                gc.enable()
    number = 1
    while True:
        elapsed = loop(number)
        if elapsed[0] >= min_time:
            break
        number = int(number * min(100.0, 1.3 * min_time / max(elapsed[0], 1e-9))) + 1
    times = [elapsed] + [loop(number) for _ in range(repeats - 1)]
    return Timed(min(w for w, _ in times) / number, min(c for _, c in times) / number)


class TimeLimit(Exception):
    pass


def with_time_limit(seconds, fn, *args):
    """fn(*args), or TimeLimit after ``seconds`` (SIGALRM; SymPy is pure Python)."""
    def handler(signum, frame):
        raise TimeLimit()
    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        return fn(*args)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def rel_err(a, b):
    """max |a - b| / max |b|."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def short_error(exc):
    text = f"{type(exc).__name__}: {exc}".strip()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    msg = lines[-1] if lines else type(exc).__name__
    return ("error: " + msg)[:160].replace("|", "/")


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def machine_info():
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OMP_THREAD_LIMIT")}
    try:   # GNU nproc honours OMP_NUM_THREADS, which this script sets to 1
        nproc = subprocess.run(["nproc"], capture_output=True, text=True, env=env).stdout.strip()
    except OSError:
        nproc = str(len(os.sched_getaffinity(0)))
    import Cython
    import sympy
    vers = [f"python {platform.python_version()}", f"numpy {np.__version__}",
            f"sympy {sympy.__version__}", f"Cython {Cython.__version__}",
            f"kanegen {kanegen.__version__}"]
    try:
        import pydy
        vers.append(f"pydy {pydy.__version__}")
    except ImportError:
        vers.append("pydy not installed")
    try:
        import pinocchio
        vers.append(f"pinocchio {pinocchio.__version__}")
    except ImportError:
        vers.append("pinocchio not installed")
    try:
        import mujoco
        vers.append(f"mujoco {mujoco.__version__}")
    except ImportError:
        vers.append("mujoco not installed")
    return {"date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
            "nproc": nproc, "cpu": cpu, "versions": ", ".join(vers),
            "platform": platform.platform(),
            "load": " ".join(f"{x:.2f}" for x in os.getloadavg())}


def fmt_us(v):
    if isinstance(v, str):
        return v
    if v is None or not np.isfinite(v):
        return "–"
    v = v * US
    if v >= 1000:
        return f"{v:,.0f}"
    if v >= 100:
        return f"{v:.0f}"
    return f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def fmt_ratio(v):
    if v is None or not np.isfinite(v):
        return "–"
    return f"{v:.0f}" if v >= 100 else (f"{v:.1f}" if v >= 10 else f"{v:.2f}")


def fmt_err(v):
    return v if isinstance(v, str) else f"{v:.1e}"


# ---------------------------------------------------------------------------------------------
# kanegen
# ---------------------------------------------------------------------------------------------
def kanegen_chain(n, workdir):
    """(CompiledModel, ModelDescription, build seconds) of chain(n) from a model file."""
    path = Path(workdir) / f"chain{n}.toml"
    path.write_text(to_toml(chain(n).to_dict()))
    t0 = time.perf_counter()
    model = kanegen.load(path)
    return model, read_model(path), time.perf_counter() - t0


def load_bundled(name):
    """(CompiledModel, load seconds) of a bundled model as a user gets it: ``kanegen.load(name)``,
    the installed extension (or a fresh build of the committed sources when it is stale)."""
    t0 = time.perf_counter()
    model = kanegen.load(name)
    return model, time.perf_counter() - t0


def random_state(desc, rng):
    """q (rotations +-1 rad, translations +-2 cm), u (+-1), in the model's coordinate order."""
    kinds = [d.kind for b in desc.bodies for d in b.dofs if d.prescribed is None]
    q = np.array([rng.uniform(-1, 1) if k == "r" else rng.uniform(-0.02, 0.02) for k in kinds])
    u = rng.uniform(-1, 1, len(kinds))
    return q, u


def time_kanegen(model, q, u, cfg):
    k = model.kernels
    n = model.n
    p = model.param_vector()
    inp = model.input_vector(0.0, p)
    x = np.concatenate([q, u])
    Mout, Fout, xout = np.empty((n, n)), np.empty(n), np.empty(2 * n)
    R = k.Rhs(p)
    t = {"M": per_call(lambda: k.mass_matrix(q, p, 0.0, Mout), *cfg),
         "F": per_call(lambda: k.forcing(q, u, 0.0, p, inp, Fout), *cfg),
         "rhs": per_call(lambda: k.rhs_inputs(0.0, x, p, inp, xout), *cfg),
         "Rhs": per_call(lambda: R(0.0, x), *cfg)}
    t["M+F"] = t["M"] + t["F"]
    return t


# ---------------------------------------------------------------------------------------------
# plain SymPy: kanegen.derive.reference.kanes_method + lambdify
# ---------------------------------------------------------------------------------------------
def lambdify_reference(desc):
    import sympy as sp

    from kanegen.derive.reference import kanes_method
    M, F, qs, us, params, ts, inputs = kanes_method(desc)
    fM = sp.lambdify([qs, params, ts], M, "numpy")
    fF = sp.lambdify([qs, us, ts, params, inputs], F, "numpy")
    return (lambda q, u, p: np.array(fM(q, p, 0.0), dtype=float),
            lambda q, u, p: np.array(fF(q, u, 0.0, p, []), dtype=float).ravel())


def lambdify_kane(kane, q_dyn, u_dyn, consts):
    """lambdify (numpy) of a KanesMethod's M and F, dynamic symbols replaced by plain ones."""
    import sympy as sp
    qs = sp.symbols(f"q0:{len(q_dyn)}", real=True)
    us = sp.symbols(f"u0:{len(u_dyn)}", real=True)
    rep = dict(zip(q_dyn, qs, strict=False))
    rep.update(zip(u_dyn, us, strict=False))
    fM = sp.lambdify([qs, consts], kane.mass_matrix.xreplace(rep), "numpy")
    fF = sp.lambdify([qs, us, consts], kane.forcing.xreplace(rep), "numpy")
    return (lambda q, u, p: np.array(fM(q, p), dtype=float),
            lambda q, u, p: np.array(fF(q, u, p), dtype=float).ravel())


def time_lambdified(mass, forcing, p, q, u, cfg):
    n = len(q)
    x = np.concatenate([q, u])

    def rhs(t, x):
        qq, uu = x[:n], x[n:]
        return np.concatenate([uu, np.linalg.solve(mass(qq, uu, p), forcing(qq, uu, p))])
    return {"M": per_call(lambda: mass(q, u, p), *cfg),
            "F": per_call(lambda: forcing(q, u, p), *cfg),
            "rhs": per_call(lambda: rhs(0.0, x), *cfg)}, rhs(0.0, x)


# ---------------------------------------------------------------------------------------------
# PyDy: the chain built the usual sympy.physics.mechanics way, Cython backend
# ---------------------------------------------------------------------------------------------
def chain_kanes_method(n):
    """KanesMethod of chain(n) (same bodies, order and parameters m, l, g as kanegen's):
    rods of length l, mass m hanging along -z, spherical joints as body-fixed x-y-z rotations,
    mass centre at -l/2 on the body z axis, inertia diag(m l^2/12, m l^2/12, m l^2/200),
    gravity -g z; u = dq/dt."""
    import sympy as sp
    from sympy.physics import mechanics as me
    q = me.dynamicsymbols(f"kgq1:{3 * n + 1}")
    u = me.dynamicsymbols(f"kgu1:{3 * n + 1}")
    m, l, g = sp.symbols("m l g", real=True)
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    parent, P = N, O
    bodies, loads = [], []
    for i in range(n):
        A = me.ReferenceFrame(f"A{i + 1}")
        A.orient_body_fixed(parent, q[3 * i:3 * i + 3], "xyz")
        if i > 0:   # joint i+1 at the distal end of link i
            Pn = P.locatenew(f"P{i + 1}", -l * parent.z)
            Pn.v2pt_theory(P, N, parent)
            P = Pn
        G = P.locatenew(f"G{i + 1}", -l / 2 * A.z)
        G.v2pt_theory(P, N, A)
        inertia = me.inertia(A, m * l ** 2 / 12, m * l ** 2 / 12, m * l ** 2 / 200)
        bodies.append(me.RigidBody(f"B{i + 1}", G, A, m, (inertia, G)))
        loads.append((G, -m * g * N.z))
        parent = A
    kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=[a.diff() - b for a, b in zip(q, u, strict=False)])
    kane.kanes_equations(bodies, loads)
    return kane, q, u, [m, l, g]


def pydy_cython_rhs(kane, q, u, consts, tmp_dir, prefix):
    import sympy as sp
    from pydy.codegen.ode_function_generators import generate_ode_function
    return generate_ode_function(kane.forcing, q, u, consts, mass_matrix=kane.mass_matrix,
                                 coordinate_derivatives=sp.Matrix(u), generator="cython",
                                 constants_arg_type="array", tmp_dir=str(tmp_dir), prefix=prefix)


# ---------------------------------------------------------------------------------------------
# Pinocchio: the same tree, primitive by primitive
# ---------------------------------------------------------------------------------------------
def _num(expr, params):
    import sympy as sp
    e = sp.sympify(expr)
    return float(e.subs({s: params[str(s)] for s in e.free_symbols}))


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def depth_first(desc):
    """Bodies in depth-first order (children in model order): Pinocchio's algorithms (crba's
    nvSubtree blocks) need every subtree's DOFs contiguous, kanegen's model order need not be."""
    children = {}
    for b in desc.bodies:
        children.setdefault(b.parent, []).append(b)
    out = []

    def visit(name):
        for c in children.get(name, []):
            out.append(c)
            visit(c.name)
    visit("ground")
    return out


def _joint_frame(b, par):
    """(R, location) of a body's joint frame in its parent (fixed x-y-z body-fixed orientation)."""
    loc = np.array([_num(c, par) for c in b.location])
    ang = [_num(a, par) for a in b.orientation]
    return _rot(0, ang[0]) @ _rot(1, ang[1]) @ _rot(2, ang[2]), loc


def _primitive(pin, d):
    """The Pinocchio 1-DOF joint of one kanegen primitive (axis in the frame before it)."""
    ax = tuple(float(a) for a in d.axis)
    i = {(1.0, 0.0, 0.0): 0, (0.0, 1.0, 0.0): 1, (0.0, 0.0, 1.0): 2}.get(ax)
    if d.kind == "r":
        return ([pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ][i]() if i is not None
                else pin.JointModelRevoluteUnaligned(*ax))
    return ([pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ][i]() if i is not None
            else pin.JointModelPrismaticUnaligned(*ax))


def pinocchio_model(desc, dfs=True, composite=True):
    """(pinocchio.Model, perm) of a kanegen ModelDescription; Pinocchio's v = kanegen's u[perm].

    Bodies are added depth-first. ``composite``: each body is one Pinocchio joint (a
    JointModelComposite of the body's primitives, each translating along / rotating about an axis
    of the frame left by the previous one; a one-primitive body gets the primitive itself)
    placed at (fixed x-y-z body-fixed orientation, location in the parent), and the body's
    inertia (mass centre, inertia about it, body axes) on it. ``composite=False``: one 1-DOF
    Pinocchio joint per primitive, massless intermediate bodies, the inertia on the last one
    (the build before issue 13, 1.8x slower). Either way the coordinates are kanegen's, and
    ``perm`` maps the orders one-to-one. ``dfs=False`` adds the bodies in kanegen's order
    instead (to show why that is wrong)."""
    import pinocchio as pin
    par = desc.parameters
    model = pin.Model()
    joint_of = {"ground": 0}
    order = []
    for b in (depth_first(desc) if dfs else desc.bodies):
        if any(d.prescribed is not None for d in b.dofs):
            raise NotImplementedError(f"prescribed DOF in body {b.name}")
        if not b.dofs:
            raise NotImplementedError(f"fixed joint of body {b.name}")
        R, loc = _joint_frame(b, par)
        placement = pin.SE3(R, loc)
        parent = joint_of[b.parent]
        if composite and len(b.dofs) > 1:
            jc = pin.JointModelComposite(len(b.dofs))
            for d in b.dofs:
                jc.addJoint(_primitive(pin, d), pin.SE3.Identity())
            parent = model.addJoint(parent, jc, placement, b.name)
        else:
            for d in b.dofs:
                parent = model.addJoint(parent, _primitive(pin, d), placement, d.name)
                placement = pin.SE3.Identity()
        order += [d.name for d in b.dofs]
        mass = _num(b.mass, par)
        c = np.array([_num(x, par) for x in b.mass_centre])
        Ic = np.array([[_num(x, par) for x in row] for row in b.inertia])
        model.appendBodyToJoint(parent, pin.Inertia(mass, c, Ic), pin.SE3.Identity())
        joint_of[b.name] = parent
    g = np.array([_num(x, par) for x in desc.gravity]) if "gravity" in desc.effects else np.zeros(3)
    model.gravity = pin.Motion(g, np.zeros(3))
    assert model.nv == model.nq == len(desc.coordinates) == len(order)
    assert model.njoints - 1 == (len(desc.bodies) if composite else len(order))
    perm = np.array([desc.coordinates.index(nm) for nm in order])
    return model, perm


def joint_laws(desc):
    """(k, c, rest) per coordinate (kanegen's order) of the linear joint springs -k (q - rest)
    and dampers -c u (zero where the effect viscous_damping is off); NotImplementedError for the
    laws the peers are not given (cubic springs, friction)."""
    par = desc.parameters
    dofs = [d for b in desc.bodies for d in b.dofs if d.prescribed is None]
    for d in dofs:
        if _num(d.cubic_stiffness, par) != 0 or _num(d.friction, par) != 0:
            raise NotImplementedError(f"cubic spring or friction on {d.name}")
    damp = "viscous_damping" in desc.effects
    return (np.array([_num(d.stiffness, par) for d in dofs]),
            np.array([_num(d.damping, par) if damp else 0.0 for d in dofs]),
            np.array([_num(d.rest, par) for d in dofs]))


def kanegen_split(kg, q, u):
    """kanegen's F split as the peers see it: (bias = gravity + velocity terms, joint laws =
    spring + damper terms, other = the rest: base motion, applied loads)."""
    terms = kg.forcing_terms(q, u)
    n = kg.n
    bias = terms["gravity"] + terms.get("velocity", np.zeros(n))
    laws = terms.get("spring", np.zeros(n)) + terms.get("damper", np.zeros(n))
    other = sum((v for k, v in terms.items()
                 if k not in ("gravity", "velocity", "spring", "damper")), np.zeros(n))
    return bias, laws, other


TOL = 1e-12          # M, bias forces, joint laws, residuals |M qdd - F| / |F|
TOL_QDD_COND = 1e-15  # qdd against kanegen's: max(TOL, TOL_QDD_COND * cond(M))


class Reference:
    """kanegen's M, F and qdd at (q, u, t = 0), in a peer's order ``perm``; the qdd tolerance
    max(1e-12, 1e-15 cond(M)) (two correct solvers differ by up to about eps cond(M)); and the
    residual |M qdd - F| / |F| of any qdd, which says which of two disagreeing answers is wrong."""
    def __init__(self, kg, q, u, perm):
        n = kg.n
        self.M = kg.mass_matrix(q)[np.ix_(perm, perm)]
        self.F = kg.forcing(q, u)[perm]
        self.qdd = kg.rhs(0.0, np.concatenate([q, u]))[n:][perm]
        self.cond = float(np.linalg.cond(self.M))
        self.tol_qdd = max(TOL, TOL_QDD_COND * self.cond)

    def residual(self, qdd):
        return float(np.max(np.abs(self.M @ qdd - self.F)) / np.max(np.abs(self.F)))

    def check(self, qdd):
        """(relative error against kanegen's qdd, residual, passes both)."""
        e, r = rel_err(qdd, self.qdd), self.residual(qdd)
        return e, r, e <= self.tol_qdd and r <= TOL


def verify_and_time_pinocchio(kg, desc, q, u, cfg):
    """Agreement with kanegen and per-call times of crba, nonLinearEffects and aba (bare and
    with the joint laws) of the composite build, and of aba of the 1-DOF-joint build. crba and
    aba take a frame convention (LOCAL, the default, or WORLD): each is checked, the ones that
    pass are timed and the faster kept; if none passes, LOCAL is timed and marked failed."""
    import pinocchio as pin
    pm, perm = pinocchio_model(desc)
    pm1, perm1 = pinocchio_model(desc, composite=False)
    assert np.array_equal(perm1, perm)
    data, data1 = pm.createData(), pm1.createData()
    ref = Reference(kg, q, u, perm)
    qp, up = np.ascontiguousarray(q[perm]), np.ascontiguousarray(u[perm])
    bias, laws_k, other = kanegen_split(kg, q, u)
    k, c, rest = (a[perm] for a in joint_laws(desc))
    kr, otherp = k * rest + other[perm], np.ascontiguousarray(other[perm])
    has_laws = bool(np.any(k) or np.any(c))

    def laws(qv, v):    # the joint laws in Python, as an ODE callable around aba would
        return kr - k * qv - c * v
    tau = laws(qp, up) if has_laws else otherp
    conv = {"LOCAL": pin.Convention.LOCAL, "WORLD": pin.Convention.WORLD}

    def sym(A):
        A = np.array(A)
        return np.triu(A) + np.triu(A, 1).T     # crba guarantees the upper triangle
    err = {"cond": ref.cond, "tol_qdd": ref.tol_qdd, "kg_res": ref.residual(ref.qdd),
           "M": max(rel_err(sym(pin.crba(pm, data, qp, cv)), ref.M) for cv in conv.values()),
           "nle": rel_err(-np.array(pin.nonLinearEffects(pm, data, qp, up)), bias[perm]),
           "laws": rel_err(laws(qp, up) - otherp, laws_k[perm]) if has_laws else None,
           "other": float(np.max(np.abs(other)))}
    if not np.all(perm == np.arange(kg.n)):     # the same tree with joints added in model order
        pm2, perm2 = pinocchio_model(desc, dfs=False)
        err["M_model_order"] = rel_err(sym(pin.crba(pm2, pm2.createData(), q[perm2])),
                                       kg.mass_matrix(q)[np.ix_(perm2, perm2)])
    for build, (mdl, dat) in (("comp", (pm, data)), ("1dof", (pm1, data1))):
        for nm, cv in conv.items():
            err[f"aba_{build}_{nm}"] = ref.check(np.array(pin.aba(mdl, dat, qp, up, tau, cv)))

    def best(make, ok=lambda nm: True):
        names = [nm for nm in conv if ok(nm)]
        times = {nm: per_call(make(conv[nm]), *cfg) for nm in (names or ["LOCAL"])}
        nm = min(times, key=lambda k: times[k].cpu)
        return times[nm], nm + ("" if names else " (failed)")
    t = {"nle": per_call(lambda: pin.nonLinearEffects(pm, data, qp, up), *cfg)}
    t["crba"], t["crba_conv"] = best(lambda cv: lambda: pin.crba(pm, data, qp, cv))
    t["aba"], t["aba_conv"] = best(lambda cv: lambda: pin.aba(pm, data, qp, up, tau, cv),
                                   lambda nm: err[f"aba_comp_{nm}"][2])
    t["aba_1dof"], t["aba_1dof_conv"] = best(
        lambda cv: lambda: pin.aba(pm1, data1, qp, up, tau, cv),
        lambda nm: err[f"aba_1dof_{nm}"][2])
    cv = conv[t["aba_conv"].split()[0]]
    t["aba+laws"] = (per_call(lambda: pin.aba(pm, data, qp, up, laws(qp, up), cv), *cfg)
                     if has_laws else t["aba"])
    t["crba+nle"] = t["crba"] + t["nle"]
    return err, t


# ---------------------------------------------------------------------------------------------
# MuJoCo: MJCF generated from the same ModelDescription
# ---------------------------------------------------------------------------------------------
def _v(a):
    return " ".join(f"{float(x):.17g}" for x in a)


def mujoco_xml(desc):
    """(MJCF text, perm) of a kanegen ModelDescription; MuJoCo's qpos = kanegen's q[perm].

    Bodies nested as in the tree (so MuJoCo numbers the DOFs depth-first, like Pinocchio); body
    pos = the joint location, xyaxes = the fixed orientation's first two columns; one hinge or
    slide joint per primitive, in order, at the body origin (MuJoCo applies a body's joints in
    turn, each about its axis in the frame the previous ones left: body-fixed sequences); the
    mass, mass centre and inertia about it (body axes) as <inertial>; the linear joint laws as
    stiffness / springref / damping; gravity as in the file; no geoms. The pipeline stages the
    model has no use for (constraints, contacts, actuation, sensors) are disabled."""
    par = desc.parameters
    k, c, rest = joint_laws(desc)
    idx = {nm: i for i, nm in enumerate(desc.coordinates)}
    children = {}
    for b in desc.bodies:
        if any(d.prescribed is not None for d in b.dofs):
            raise NotImplementedError(f"prescribed DOF in body {b.name}")
        children.setdefault(b.parent, []).append(b)
    order, lines = [], []

    def body(b, ind):
        R, loc = _joint_frame(b, par)
        lines.append(f'{ind}<body name="{b.name}" pos="{_v(loc)}" '
                     f'xyaxes="{_v(R[:, 0])} {_v(R[:, 1])}">')
        I = [[_num(x, par) for x in row] for row in b.inertia]
        full = [I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]]
        lines.append(f'{ind}  <inertial pos="{_v(_num(x, par) for x in b.mass_centre)}" '
                     f'mass="{_num(b.mass, par):.17g}" fullinertia="{_v(full)}"/>')
        for d in b.dofs:
            i = idx[d.name]
            kind = "hinge" if d.kind == "r" else "slide"
            lines.append(f'{ind}  <joint name="{d.name}" type="{kind}" pos="0 0 0" '
                         f'axis="{_v(d.axis)}" stiffness="{k[i]:.17g}" '
                         f'springref="{rest[i]:.17g}" damping="{c[i]:.17g}"/>')
            order.append(d.name)
        for ch in children.get(b.name, []):
            body(ch, ind + "  ")
        lines.append(f"{ind}</body>")
    for b in children.get("ground", []):
        body(b, "    ")
    g = [_num(x, par) for x in desc.gravity] if "gravity" in desc.effects else [0, 0, 0]
    flags = " ".join(f'{f}="disable"' for f in ("constraint", "contact", "equality", "limit",
                                                 "frictionloss", "actuation", "sensor"))
    xml = "\n".join([f'<mujoco model="{desc.name}">',
                     '  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false"/>',
                     f'  <option gravity="{_v(g)}" integrator="Euler" timestep="0.001">',
                     f"    <flag {flags}/>", "  </option>", "  <worldbody>", *lines,
                     "  </worldbody>", "</mujoco>"])
    return xml, np.array([idx[nm] for nm in order])


def verify_and_time_mujoco(kg, desc, q, u, cfg):
    """Verification errors and per-call times of mj_forward and of its position + velocity
    stages (mj_fwdPosition + mj_fwdVelocity), on an MjData holding the state."""
    import mujoco
    xml, perm = mujoco_xml(desc)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    n = kg.n
    assert m.nq == m.nv == n and [m.joint(j).name for j in range(m.njnt)] == \
        [desc.coordinates[i] for i in perm]
    bias, laws_k, other = kanegen_split(kg, q, u)
    d.qpos[:], d.qvel[:] = q[perm], u[perm]
    d.qfrc_applied[:] = other[perm]       # base motion and loads: zero at t = 0 here
    mujoco.mj_forward(m, d)
    Mm = np.zeros((n, n))
    mujoco.mj_fullM(m, d, Mm)            # MuJoCo >= 3.3 (before: mj_fullM(m, Mm, d.qM))
    ref = Reference(kg, q, u, perm)
    err = {"M": rel_err(Mm, ref.M), "bias": rel_err(-np.array(d.qfrc_bias), bias[perm]),
           "laws": rel_err(np.array(d.qfrc_passive), laws_k[perm]) if np.any(laws_k) else None,
           "qacc": ref.check(np.array(d.qacc))}
    t = {"forward": per_call(lambda: mujoco.mj_forward(m, d), *cfg),
         "pos+vel": per_call(lambda: (mujoco.mj_fwdPosition(m, d), mujoco.mj_fwdVelocity(m, d)),
                             *cfg)}
    return err, t


def run_peers(name, kg, desc, q, u, cfg, row, have_pin, have_mj):
    """Pinocchio and MuJoCo on one model: agreement with kanegen into row["agree_pin"] /
    row["agree_mj"], times into row["pin"] / row["mj"] (or the reason there are none)."""
    for key, have, label, fn in (("pin", have_pin, "Pinocchio", verify_and_time_pinocchio),
                                 ("mj", have_mj, "MuJoCo", verify_and_time_mujoco)):
        if not have:
            row[key] = "not installed"
            continue
        log(f"{name}: {label}")
        try:
            row["agree_" + key], row[key] = fn(kg, desc, q, u, cfg)
        except Exception as exc:    # noqa: BLE001 - recorded in the table
            row[key] = short_error(exc)


# ---------------------------------------------------------------------------------------------
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="short timing loops (0.05 s x 3), SymPy limit 10 s, no lambdify "
                         "fallback for chains over the limit")
    ap.add_argument("--sympy-limit", type=float, default=None,
                    help="time limit (s) of one plain-SymPy derivation (default 120, quick 10)")
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--chains", type=int, nargs="+", default=list(CHAINS), metavar="N",
                    help=f"chain lengths (default {' '.join(map(str, CHAINS))})")
    args = ap.parse_args(argv)
    cfg = (0.05, 3) if args.quick else (0.2, 5)
    limit = args.sympy_limit if args.sympy_limit is not None else (10.0 if args.quick else 120.0)
    t_start = time.perf_counter()
    rng = np.random.default_rng(args.seed)
    info = machine_info()

    try:
        import pydy  # noqa: F401
        from pydy.codegen import ode_function_generators  # noqa: F401
        have_pydy = True
    except ImportError:
        have_pydy = False
    try:
        import pinocchio  # noqa: F401
        have_pin = True
    except ImportError:
        have_pin = False
    try:
        import mujoco  # noqa: F401
        have_mj = True
    except ImportError:
        have_mj = False

    work = Path(tempfile.mkdtemp(prefix="kanegen_bench_"))
    rows, verif, setup = [], [], []
    try:
        sympy_over = None   # first n whose reference derivation was over the limit
        for n in args.chains:
            name = f"chain{n}"
            log(f"{name}: kanegen build")
            try:
                if n == BUNDLED_CHAIN:     # the bundled file is chain(4)'s
                    (kg, t_build), desc = load_bundled(name), read_model(model_path(name))
                    assert desc.bodies == chain(n).describe().bodies
                else:
                    kg, desc, t_build = kanegen_chain(n, work)
            except Exception as exc:    # noqa: BLE001 - recorded in the table, go on
                rows.append({"model": name, "dof": 3 * n, "kg": short_error(exc)})
                continue
            q, u = random_state(desc, rng)
            x = np.concatenate([q, u])
            p = kg.param_vector()
            rhs_k = kg.rhs(0.0, x)
            row = {"model": name, "dof": kg.n, "kg": time_kanegen(kg, q, u, cfg)}
            setup.append((name, "kanegen load (bundled sources)" if n == BUNDLED_CHAIN else
                          "kanegen derive + generate + compile (compile skipped on a cache hit)",
                          t_build))
            baseline = n in BASELINE_CHAINS

            # -- plain SymPy (reference derivation) + lambdify
            if baseline:
                if sympy_over is not None:
                    row["lam"] = f"skipped: derivation > {limit:.0f} s already at n={sympy_over}"
                else:
                    log(f"{name}: SymPy reference derivation (limit {limit:.0f} s)")
                    t0 = time.perf_counter()
                    try:
                        mass, forcing = with_time_limit(limit, lambdify_reference, desc)
                        setup.append((name, "SymPy kanes_method + lambdify", time.perf_counter() - t0))
                        row["lam"], rhs_l = time_lambdified(mass, forcing, p, q, u, cfg)
                        verif.append((name, "lambdify rhs vs kanegen rhs", rel_err(rhs_l, rhs_k)))
                    except TimeLimit:
                        sympy_over = n
                        row["lam"] = f"derivation > {limit:.0f} s"
                        setup.append((name, "SymPy kanes_method", f"> {limit:.0f} (stopped)"))
                    except Exception as exc:    # noqa: BLE001 - recorded in the table
                        row["lam"] = short_error(exc)

            # -- PyDy (Cython), and lambdify of the same derivation where the reference is over
            if baseline and not have_pydy:
                row["pydy"] = "not installed"
            elif baseline:
                log(f"{name}: PyDy derivation + Cython")
                try:
                    t0 = time.perf_counter()
                    kane, qd, ud, consts = chain_kanes_method(n)
                    t1 = time.perf_counter()
                    f = pydy_cython_rhs(kane, qd, ud, consts, work / f"pydy_{name}", f"pydy_{name}")
                    t2 = time.perf_counter()
                    setup.append((name, "PyDy-style KanesMethod derivation", t1 - t0))
                    setup.append((name, "PyDy Cython codegen + compile", t2 - t1))
                    pv = np.asarray(p, dtype=float)
                    rhs_p = f(x, 0.0, pv)
                    verif.append((name, "PyDy rhs vs kanegen rhs", rel_err(rhs_p, rhs_k)))
                    row["pydy"] = {"rhs": per_call(lambda: f(x, 0.0, pv), *cfg)}
                    if isinstance(row.get("lam"), str) and "derivation >" in row["lam"] \
                            and not args.quick:
                        log(f"{name}: lambdify of the PyDy-style derivation")
                        t0 = time.perf_counter()
                        mass, forcing = lambdify_kane(kane, qd, ud, consts)
                        setup.append((name, "lambdify of the PyDy-style derivation",
                                      time.perf_counter() - t0))
                        row["lam_alt"], rhs_l = time_lambdified(mass, forcing, p, q, u, cfg)
                        verif.append((name, "lambdify (PyDy-style derivation) rhs vs kanegen rhs",
                                      rel_err(rhs_l, rhs_k)))
                    del kane
                except Exception as exc:    # noqa: BLE001 - recorded in the table
                    row["pydy"] = short_error(exc)

            # -- Pinocchio, MuJoCo
            run_peers(name, kg, desc, q, u, cfg, row, have_pin, have_mj)
            rows.append(row)

    finally:
        shutil.rmtree(work, ignore_errors=True)

    # -- the 78-DOF seated human
    log("human13: kanegen")
    try:
        kg, t_load = load_bundled("human13")
    except Exception as exc:    # noqa: BLE001 - recorded in the table
        rows.append({"model": "human13", "dof": 78, "kg": short_error(exc)})
        kg = None
    if kg is not None:
        setup.append(("human13", "kanegen load (bundled sources)", t_load))
        desc = read_model(model_path("human13"))
        assert desc.coordinates == kg.coordinates
        q, u = random_state(desc, rng)
        row = {"model": "human13", "dof": kg.n, "kg": time_kanegen(kg, q, u, cfg),
               "lam": "not run (78 DOF)", "pydy": "not run (78 DOF)"}
        run_peers("human13", kg, desc, q, u, cfg, row, have_pin, have_mj)
        rows.append(row)

    report(rows, verif, setup, info, cfg, limit, time.perf_counter() - t_start, args)
    return 0


def fmt_cw(v):
    """'CPU (wall)' of a Timed, in µs."""
    if isinstance(v, Timed):
        return f"{fmt_us(v.cpu)} ({fmt_us(float(v))})"
    return fmt_us(v)


def best_passing_aba(t):
    """The faster of Pinocchio's composite and 1-DOF-joint aba among those that pass the checks
    (None if neither does); for the models with joint laws, the composite's with the laws."""
    ok = [t[k] for k, c in (("aba+laws", "aba_conv"), ("aba_1dof", "aba_1dof_conv"))
          if not t[c].endswith("(failed)")]
    return min(ok, key=lambda v: v.cpu) if ok else None


def cpu_ratio(a, b):
    return a.cpu / b.cpu if isinstance(a, Timed) and isinstance(b, Timed) else None


def report(rows, verif, setup, info, cfg, limit, wall, args):
    P = print
    P("# kanegen per-call benchmark\n")
    P(f"- date: {info['date']}")
    P(f"- machine: {info['cpu']}, nproc = {info['nproc']} ({info['platform']})")
    P(f"- load average at start: {info['load']}, at the end: "
      f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    P(f"- software: {info['versions']}")
    P(f"- timing: best of {cfg[1]} loops of >= {cfg[0]} s, one Python call each "
      f"(`{'--quick' if args.quick else 'full'}` run); SymPy derivation limit {limit:.0f} s; "
      f"BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS')}\n")

    P("## Against Pinocchio and MuJoCo (µs per call: thread CPU (wall))\n")
    P("kanegen rhs: the raw kernel `rhs_inputs(t, x, p, inputs, out)` into a preallocated array; "
      "Rhs(): the `kernels.Rhs(p)` callable (what `model.rhs_function()` returns, solve_ivp-style, "
      "allocates its result); M + F: `mass_matrix` + `forcing`, raw. Pinocchio (composite joints, "
      "one per body): `aba(model, data, q, v, tau)` with tau = the joint laws by numpy in the "
      "same call (models without joint laws: tau fixed); crba + nle: `crba` + "
      "`nonLinearEffects`. MuJoCo: `mj_forward(m, d)` on a prepared MjData (joint laws as its "
      "passive forces); fwdPosition + fwdVelocity: M factorised, bias and passive forces. "
      "Ratios by thread CPU time.\n")
    P("| model | DOF | kanegen rhs | kanegen Rhs() | Pinocchio aba | Pinocchio crba + nle | "
      "MuJoCo mj_forward | kanegen M + F | MuJoCo fwdPosition + fwdVelocity | rhs / aba | "
      "Rhs() / aba | rhs / mj_forward | Rhs() / mj_forward | (M + F) / (crba + nle) |")
    P("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    ratios = {}
    for r in rows:
        kg = r["kg"]
        if isinstance(kg, str):
            P(f"| {r['model']} | {r['dof']} | kanegen {kg} |" + " |" * 12)
            continue
        pin_, mj = r.get("pin"), r.get("mj")
        pin_ok, mj_ok = isinstance(pin_, dict), isinstance(mj, dict)
        rr = {"dof": r["dof"], "rhs": kg["rhs"], "Rhs": kg["Rhs"],
              "aba": cpu_ratio(kg["rhs"], pin_["aba+laws"]) if pin_ok else None,
              "Rhs_aba": cpu_ratio(kg["Rhs"], pin_["aba+laws"]) if pin_ok else None,
              "mj": cpu_ratio(kg["rhs"], mj["forward"]) if mj_ok else None,
              "Rhs_mj": cpu_ratio(kg["Rhs"], mj["forward"]) if mj_ok else None,
              "mf": cpu_ratio(kg["M+F"], pin_["crba+nle"]) if pin_ok else None,
              "aba_bare": cpu_ratio(kg["rhs"], pin_["aba"]) if pin_ok else None,
              "Rhs_aba_bare": cpu_ratio(kg["Rhs"], pin_["aba"]) if pin_ok else None,
              "aba_ok": cpu_ratio(kg["rhs"], best_passing_aba(pin_)) if pin_ok else None,
              "Rhs_aba_ok": cpu_ratio(kg["Rhs"], best_passing_aba(pin_)) if pin_ok else None}
        ratios[r["model"]] = rr
        failed = pin_ok and pin_["aba_conv"].endswith("(failed)")
        pcols = ([fmt_cw(pin_["aba+laws"]) + (" †" if failed else ""), fmt_cw(pin_["crba+nle"])]
                 if pin_ok else [pin_ or "–", ""])
        mcols = ([fmt_cw(mj["forward"])] if mj_ok else [mj or "–"])
        P(f"| {r['model']} | {r['dof']} | {fmt_cw(kg['rhs'])} | {fmt_cw(kg['Rhs'])} | "
          + " | ".join(pcols + mcols) + f" | {fmt_cw(kg['M+F'])} | "
          f"{fmt_cw(mj['pos+vel']) if mj_ok else '–'} | "
          + " | ".join(fmt_ratio(rr[k]) for k in ("aba", "Rhs_aba", "mj", "Rhs_mj", "mf")) + " |")

    if any(isinstance(r.get("pin"), dict) and r["pin"]["aba_conv"].endswith("(failed)")
           for r in rows):
        P("\n† Pinocchio's composite aba fails the qdd check in both conventions on this model "
          "(see the agreement table): the time is of a wrong answer.")
    P("\n## Pinocchio builds (µs per call: thread CPU (wall))\n")
    P("aba of the composite build with tau fixed and with the joint laws computed in the call; "
      "aba of the build with one 1-DOF joint per coordinate (massless intermediate bodies, the "
      "script's build before issue 13), tau fixed; crba and aba timed in the frame conventions "
      "(LOCAL, the default, and WORLD) whose result passes the checks, the faster kept.\n")
    P("| model | DOF | aba composite | aba composite + joint laws | aba 1-DOF joints | "
      "1-DOF / composite | convention (aba, crba, aba 1-DOF) |")
    P("|---|---:|---:|---:|---:|---:|---|")
    for r in rows:
        pin_ = r.get("pin")
        if not isinstance(pin_, dict):
            continue
        P(f"| {r['model']} | {r['dof']} | {fmt_cw(pin_['aba'])} | {fmt_cw(pin_['aba+laws'])} | "
          f"{fmt_cw(pin_['aba_1dof'])} | {fmt_ratio(cpu_ratio(pin_['aba_1dof'], pin_['aba']))} | "
          f"{pin_['aba_conv']}, {pin_['crba_conv']}, {pin_['aba_1dof_conv']} |")

    P("\n## Against plain SymPy and PyDy (µs per call, wall)\n")
    P("kanegen M, F, rhs: the raw kernels `mass_matrix(q,p,t,out)`, `forcing(q,u,t,p,inputs,out)`, "
      "`rhs_inputs(t,x,p,inputs,out)` into preallocated arrays; Rhs(): the `kernels.Rhs(p)` "
      "callable (solve_ivp-style, allocates its result). lambdify rhs = (u, numpy.linalg.solve(M, "
      "F)); PyDy rhs: `f(x, t, p)` of the Cython backend.\n")
    P("| model | DOF | kanegen M | kanegen F | kanegen rhs | kanegen Rhs() | lambdify M | "
      "lambdify F | lambdify rhs | PyDy rhs | lambdify rhs / kanegen Rhs() | "
      "PyDy rhs / kanegen Rhs() | PyDy rhs / kanegen rhs (raw) |")
    P("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        kg = r["kg"]
        if isinstance(kg, str):
            continue
        lam = r.get("lam")
        mark = ""
        if isinstance(lam, str) and "lam_alt" in r:
            lam, mark = r["lam_alt"], " ‡"
        if isinstance(lam, str):
            lcols = [lam, "", ""]
        elif lam is None:
            lcols = ["–", "–", "–"]
        else:
            lcols = [fmt_us(lam["M"]) + mark, fmt_us(lam["F"]) + mark, fmt_us(lam["rhs"]) + mark]
        pyd = r.get("pydy")
        pcol = "–" if pyd is None else (pyd if isinstance(pyd, str) else fmt_us(pyd["rhs"]))
        lam_r = lam["rhs"] / kg["Rhs"] if isinstance(lam, dict) else None
        py_r = pyd["rhs"] / kg["Rhs"] if isinstance(pyd, dict) else None
        py_raw = pyd["rhs"] / kg["rhs"] if isinstance(pyd, dict) else None
        ratios.setdefault(r["model"], {}).update(lam=lam_r, lam_alt="lam_alt" in r, pydy=py_r,
                                                 pydy_raw=py_raw)
        P(f"| {r['model']} | {r['dof']} | {fmt_us(kg['M'])} | {fmt_us(kg['F'])} | "
          f"{fmt_us(kg['rhs'])} | {fmt_us(kg['Rhs'])} | " + " | ".join(lcols) + f" | {pcol} | "
          f"{fmt_ratio(lam_r)}{mark} | {fmt_ratio(py_r)} | {fmt_ratio(py_raw)} |")
    if any("lam_alt" in r for r in rows):
        P(f"\n‡ `kanegen.derive.reference.kanes_method` took longer than {limit:.0f} s; lambdify of the "
          "PyDy-style KanesMethod derivation (the expressions PyDy compiles) instead.")

    P("\n## Agreement with the peers (max |difference| / max |reference|, same random state)\n")
    P("Pinocchio's joints and MuJoCo's bodies are added depth-first; for the chains that is "
      "kanegen's order, for human13 (legs listed before the arms hanging off the upper torso) "
      "the peers' v is a fixed permutation of kanegen's u, and the comparison maps one onto the "
      f"other. Tolerances: M, bias forces (-(gravity + velocity terms of F) against nle / "
      f"qfrc_bias) and joint laws (spring + damper terms of F against the numpy laws fed to aba "
      f"/ MuJoCo's qfrc_passive) {TOL:.0e}; qdd (aba, qacc against kanegen's rhs) "
      f"max({TOL:.0e}, {TOL_QDD_COND:.0e} cond(M)), since two correct solvers differ by up to "
      f"about eps cond(M); every qdd also as its residual |M qdd - F| / |F| with kanegen's M "
      f"and F (tolerance {TOL:.0e}), which says which side is wrong when two disagree. qdd "
      f"cells: error / residual; ✗ = over a tolerance. Pinocchio's M: both conventions.\n")
    P("| model | DOF | cond(M) | qdd tol | kanegen rhs residual | Pinocchio M | nle | joint laws "
      "| aba composite LOCAL | aba composite WORLD | aba 1-DOF LOCAL | aba 1-DOF WORLD | "
      "MuJoCo M | qfrc_bias | qfrc_passive | qacc |")
    P("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")

    def e1(v, tol=TOL):
        if v is None:
            return "–"
        return f"{v:.1e}" + ("" if v <= tol else " ✗")

    def e2(v):
        e, r, ok = v
        return f"{e:.1e} / {r:.1e}" + ("" if ok else " ✗")
    info_rows, fails = [], []
    for r in rows:
        ap, am = r.get("agree_pin"), r.get("agree_mj")
        if ap is None and am is None:
            continue
        ref = ap or {}
        cells = [f"{ref['cond']:.1e}" if ap else "–", f"{ref['tol_qdd']:.0e}" if ap else "–",
                 e1(ref.get("kg_res")) if ap else "–"]
        if ap:
            cells += [e1(ap["M"]), e1(ap["nle"]), e1(ap["laws"])]
            cells += [e2(ap[f"aba_{b}_{c}"]) for b in ("comp", "1dof") for c in ("LOCAL", "WORLD")]
            if max(ap["M"], ap["nle"], ap["laws"] or 0) > TOL:
                fails.append(f"{r['model']}: Pinocchio M, nle or joint laws")
            if ap["kg_res"] > TOL:
                fails.append(f"{r['model']}: kanegen's own residual")
            pt = r.get("pin") if isinstance(r.get("pin"), dict) else {}
            for what, conv_key, build in (("aba (composite)", "aba_conv", "comp"),
                                          ("aba (1-DOF joints)", "aba_1dof_conv", "1dof")):
                if pt.get(conv_key, "").endswith("(failed)"):
                    fails.append(f"{r['model']}: Pinocchio {what} in both conventions, so the "
                                 f"timed one is wrong")
                elif pt:
                    bad = [c for c in ("LOCAL", "WORLD") if not ap[f"aba_{build}_{c}"][2]]
                    if bad:
                        info_rows.append(f"{r['model']}: Pinocchio {what} fails in the {bad[0]} "
                                         f"convention (not timed)")
            if "M_model_order" in ap:
                info_rows.append(f"{r['model']}: Pinocchio crba with the joints added in kanegen's "
                                 f"(not depth-first) body order differs from M by "
                                 f"{ap['M_model_order']:.1e} (why the builds go depth-first)")
            if ap["other"]:
                info_rows.append(f"{r['model']}: other terms of F (base motion, loads) up to "
                                 f"{ap['other']:.1e}, given to both peers")
        else:
            cells += [r.get("pin", "–")] + [""] * 6
        if am:
            cells += [e1(am["M"]), e1(am["bias"]), e1(am["laws"]), e2(am["qacc"])]
            if max(am["M"], am["bias"], am["laws"] or 0) > TOL or not am["qacc"][2]:
                fails.append(f"{r['model']}: MuJoCo")
        else:
            cells += [r.get("mj", "–"), "", "", ""]
        P(f"| {r['model']} | {r['dof']} | " + " | ".join(cells) + " |")
    P("\nEvery check within tolerance on every model: "
      + ("yes" if not fails else "NO -- " + "; ".join(fails)) + "".join(f"\n- {t}" for t in info_rows))

    if verif:
        P("\n## Agreement of the SymPy and PyDy baselines\n")
        P("| model | check | relative error |")
        P("|---|---|---:|")
        for m, what, e in verif:
            P(f"| {m} | {what} | {fmt_err(e)} |")

    P("\n## Setup cost (s, not per call)\n")
    P("| model | step | seconds |")
    P("|---|---|---:|")
    for m, what, s in setup:
        P(f"| {m} | {what} | {s if isinstance(s, str) else f'{s:.1f}'} |")

    P("\n## Targets\n")
    c4 = ratios.get("chain4", {})
    if c4.get("pydy") is not None:
        ok = c4["pydy"] >= 1.0
        P(f"- rhs at least as fast as PyDy's Cython rhs, 12-DOF chain: "
          f"{'MET' if ok else 'NOT MET'} (PyDy / kanegen Rhs() = {fmt_ratio(c4['pydy'])}, "
          f"raw kernel {fmt_ratio(c4['pydy_raw'])})")
    else:
        P("- rhs at least as fast as PyDy's Cython rhs, 12-DOF chain: not measured (PyDy unavailable)")
    lam = [(m, v["lam"], v["lam_alt"]) for m, v in ratios.items() if v.get("lam") is not None]
    if lam:
        worst = min(lam, key=lambda t: t[1])
        ok = worst[1] >= 20
        P(f"- >= 20x faster than lambdify: {'MET' if ok else 'NOT MET'} on every model measured "
          f"({', '.join(f'{m} {fmt_ratio(v)}x' + (' ‡' if a else '') for m, v, a in lam)}; "
          f"smallest {worst[0]})" if ok else
          f"- >= 20x faster than lambdify: NOT MET ({', '.join(f'{m} {fmt_ratio(v)}x' for m, v, a in lam)})")
    else:
        P("- >= 20x faster than lambdify: not measured")
    h = ratios.get("human13", {})
    if h.get("mf") is not None:
        P(f"- M + F within 3x of Pinocchio (crba + nle), 78-DOF tree: "
          f"{'MET' if h['mf'] <= 3 else 'NOT MET'} (ratio {fmt_ratio(h['mf'])})")
    for peer, key in (("Pinocchio aba (+ joint laws)", "aba"), ("MuJoCo mj_forward", "mj")):
        rk, rc = h.get(key), h.get("Rhs_" + key)
        if rk is None:
            P(f"- 78-DOF human13 rhs <= 1.0x {peer}: not measured")
            continue
        bare = (f"; against bare aba (tau fixed, laws not computed) raw "
                f"{fmt_ratio(h['aba_bare'])}, Rhs() {fmt_ratio(h['Rhs_aba_bare'])}"
                if key == "aba" else "")
        P(f"- 78-DOF human13 rhs <= 1.0x {peer} (issue 13): raw kernel "
          f"{'MET' if rk <= 1 else 'NOT MET'} ({fmt_ratio(rk)}), Rhs() callable "
          f"{'MET' if rc <= 1 else 'NOT MET'} ({fmt_ratio(rc)}){bare}")
    ch = sorted(((v["dof"], m, v) for m, v in ratios.items()
                 if m.startswith("chain") and v.get("aba") is not None and v["dof"] >= 12))
    if ch:
        worst = max(v["aba"] for _, _, v in ch)
        P(f"- chain(n) rhs / aba <= 1.5 at every n up to 192 DOF (issue 13): "
          f"{'MET' if worst <= 1.5 else 'NOT MET'} (raw rhs / aba "
          + ", ".join(f"{m} {fmt_ratio(v['aba'])}" for _, m, v in ch) + "; Rhs() / aba "
          + ", ".join(f"{fmt_ratio(v['Rhs_aba'])}" for _, _, v in ch) + ")")
        P("- the same against the faster Pinocchio build whose aba passes the checks: "
          + ", ".join(f"{m} {fmt_ratio(v['aba_ok'])} (Rhs() {fmt_ratio(v['Rhs_aba_ok'])})"
                      for _, m, v in ch))
        P("- chain(n) rhs growing linearly: raw rhs CPU µs per DOF "
          + ", ".join(f"{m} {v['rhs'].cpu * US / d:.3f}" for d, m, v in ch))
    P(f"\nTotal wall time of this run: {wall:.0f} s")


if __name__ == "__main__":
    sys.exit(main())
