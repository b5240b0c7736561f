#!/usr/bin/env python3
"""Per-call time of kanegen's compiled kernels against baselines measured in the same run.

    python3 benchmarks/bench_percall.py [--quick] [--sympy-limit SECONDS]

Models: N-link 3D pendulum chains (``kanegen.models.chain(n)``: uniform rods, spherical joints as
body-fixed x-y-z rotations, 3n DOF) for n = 1, 2, 3, 4 (n = 8 for kanegen and Pinocchio only), and
the 78-DOF seated human ``human13`` (13 bodies on six-DOF joints).

Baselines (each optional; a missing package gives a "not installed" entry):

* plain SymPy: ``kanegen.derive.reference.kanes_method`` (SymPy's ``KanesMethod`` on the model built in
  global frames) + ``lambdify`` (numpy) of M and F, rhs = (u, solve(M, F)); the derivation runs
  under a time limit. Where it is over the limit, lambdify of the PyDy-style derivation below is
  timed instead (marked in the table).
* PyDy's Cython backend: ``generate_ode_function(..., generator='cython')`` on a ``KanesMethod``
  of the same chain built the usual PyDy way (``orient_body_fixed``, ``v2pt_theory``).
* Pinocchio: the same kinematic trees (each rotation / translation primitive of a kanegen joint as
  one RX/RY/RZ/PX/PY/PZ joint, massless intermediate bodies; the joint's location and fixed
  orientation as the placement of its first primitive), checked against kanegen first: crba = M,
  nonLinearEffects = -(gravity + velocity terms of F), aba(tau = the other terms of F) = rhs.

Every number is the best of several repeats of a loop of >= 0.2 s (--quick: 0.05 s) of one
Python call; the machine is small and shared, so read the ratios (same run) rather than the
absolute times. BLAS threads are limited to one.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import kanegen  # noqa: E402
from kanegen.model import read_model, to_toml  # noqa: E402
from kanegen.models import chain, model_path  # noqa: E402

US = 1e6
CHAINS = (1, 2, 3, 4, 8)       # kanegen and Pinocchio
BASELINE_CHAINS = (1, 2, 3, 4) # lambdify, PyDy


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
def per_call(f, min_time, repeats):
    """Best time of one call of f (s): loops of >= min_time s, best of ``repeats``."""
    timer = timeit.Timer(f)
    number = 1
    while True:
        elapsed = timer.timeit(number)
        if elapsed >= min_time:
            break
        number = int(number * min(100.0, 1.3 * min_time / max(elapsed, 1e-9))) + 1
    times = [elapsed] + timer.repeat(repeats - 1, number)
    return min(times) / number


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


def pinocchio_model(desc, dfs=True):
    """(pinocchio.Model, perm) of a kanegen ModelDescription; Pinocchio's v = kanegen's u[perm].

    Bodies are added depth-first. Each joint: placement = (fixed x-y-z body-fixed orientation,
    location in the parent), then one 1-DOF Pinocchio joint per primitive (translation along /
    rotation about an axis of the frame left by the previous primitive), the body's inertia
    (mass centre, inertia about it, body axes) on the last one. So every kanegen coordinate is
    one Pinocchio joint of the same name, and ``perm`` maps the orders one-to-one.
    ``dfs=False`` adds the bodies in kanegen's order instead (to show why that is wrong)."""
    import pinocchio as pin
    par = desc.parameters
    model = pin.Model()
    joint_of = {"ground": 0}
    unit = {(1.0, 0.0, 0.0): 0, (0.0, 1.0, 0.0): 1, (0.0, 0.0, 1.0): 2}
    for b in (depth_first(desc) if dfs else desc.bodies):
        if any(d.prescribed is not None for d in b.dofs):
            raise NotImplementedError(f"prescribed DOF in body {b.name}")
        loc = np.array([_num(c, par) for c in b.location])
        ang = [_num(a, par) for a in b.orientation]
        R = _rot(0, ang[0]) @ _rot(1, ang[1]) @ _rot(2, ang[2])
        placement = pin.SE3(R, loc)
        parent = joint_of[b.parent]
        if not b.dofs:
            raise NotImplementedError(f"fixed joint of body {b.name}")
        for d in b.dofs:
            ax = tuple(float(a) for a in d.axis)
            i = unit.get(ax)
            if d.kind == "r":
                jm = ([pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ][i]() if i is not None
                      else pin.JointModelRevoluteUnaligned(*ax))
            else:
                jm = ([pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ][i]() if i is not None
                      else pin.JointModelPrismaticUnaligned(*ax))
            parent = model.addJoint(parent, jm, placement, d.name)
            placement = pin.SE3.Identity()
        mass = _num(b.mass, par)
        c = np.array([_num(x, par) for x in b.mass_centre])
        Ic = np.array([[_num(x, par) for x in row] for row in b.inertia])
        model.appendBodyToJoint(parent, pin.Inertia(mass, c, Ic), pin.SE3.Identity())
        joint_of[b.name] = parent
    g = np.array([_num(x, par) for x in desc.gravity]) if "gravity" in desc.effects else np.zeros(3)
    model.gravity = pin.Motion(g, np.zeros(3))
    names = [model.names[j] for j in range(1, model.njoints)]
    assert model.nv == model.nq == len(desc.coordinates) == len(names)
    assert all(model.joints[j].idx_v == j - 1 for j in range(1, model.njoints))
    perm = np.array([desc.coordinates.index(nm) for nm in names])
    return model, perm


def verify_and_time_pinocchio(kg, desc, q, u, cfg):
    """Verification errors and per-call times of crba, nonLinearEffects and aba."""
    import pinocchio as pin
    pm, perm = pinocchio_model(desc)
    data = pm.createData()
    n = kg.n
    qp, up = np.ascontiguousarray(q[perm]), np.ascontiguousarray(u[perm])
    Mp = np.array(pin.crba(pm, data, qp))
    Mp = np.triu(Mp) + np.triu(Mp, 1).T         # crba guarantees the upper triangle
    nle = np.array(pin.nonLinearEffects(pm, data, qp, up))
    terms = kg.forcing_terms(q, u)
    gv = terms["gravity"] + terms.get("velocity", 0.0)
    tau = sum((v for k, v in terms.items() if k not in ("gravity", "velocity")), np.zeros(n))
    taup = np.ascontiguousarray(tau[perm])
    qdd_p = np.array(pin.aba(pm, data, qp, up, taup))
    qdd_k = kg.rhs(0.0, np.concatenate([q, u]))[n:]
    err = {"M": rel_err(Mp, kg.mass_matrix(q)[np.ix_(perm, perm)]),
           "nle": rel_err(-nle, gv[perm]), "aba": rel_err(qdd_p, qdd_k[perm]),
           "identity": bool(np.all(perm == np.arange(n)))}
    if not err["identity"]:     # the same tree with joints added in kanegen's (non-DFS) order
        pm2, perm2 = pinocchio_model(desc, dfs=False)
        M2 = np.array(pin.crba(pm2, pm2.createData(), q[perm2]))
        M2 = np.triu(M2) + np.triu(M2, 1).T
        err["M_model_order"] = rel_err(M2, kg.mass_matrix(q)[np.ix_(perm2, perm2)])
    t = {"crba": per_call(lambda: pin.crba(pm, data, qp), *cfg),
         "nle": per_call(lambda: pin.nonLinearEffects(pm, data, qp, up), *cfg),
         "aba": per_call(lambda: pin.aba(pm, data, qp, up, taup), *cfg)}
    t["crba+nle"] = t["crba"] + t["nle"]
    return err, t


# ---------------------------------------------------------------------------------------------
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="short timing loops (0.05 s x 3), SymPy limit 10 s, no lambdify "
                         "fallback for chains over the limit")
    ap.add_argument("--sympy-limit", type=float, default=None,
                    help="time limit (s) of one plain-SymPy derivation (default 120, quick 10)")
    ap.add_argument("--seed", type=int, default=2)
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

    work = Path(tempfile.mkdtemp(prefix="kanegen_bench_"))
    rows, verif, setup = [], [], []
    try:
        sympy_over = None   # first n whose reference derivation was over the limit
        for n in CHAINS:
            name = f"chain{n}"
            log(f"{name}: kanegen build")
            try:
                kg, desc, t_build = kanegen_chain(n, work)
            except Exception as exc:    # noqa: BLE001 - recorded in the table, go on
                rows.append({"model": name, "dof": 3 * n, "kg": short_error(exc)})
                continue
            q, u = random_state(desc, rng)
            x = np.concatenate([q, u])
            p = kg.param_vector()
            rhs_k = kg.rhs(0.0, x)
            row = {"model": name, "dof": kg.n, "kg": time_kanegen(kg, q, u, cfg)}
            setup.append((name, "kanegen derive + generate + compile (compile skipped on a cache hit)", t_build))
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

            # -- Pinocchio
            if not have_pin:
                row["pin"] = "not installed"
            else:
                log(f"{name}: Pinocchio")
                try:
                    err, row["pin"] = verify_and_time_pinocchio(kg, desc, q, u, cfg)
                    verif.append((name, "Pinocchio crba vs kanegen M", err["M"]))
                    verif.append((name, "Pinocchio nle vs -(kanegen F gravity+velocity)", err["nle"]))
                    verif.append((name, "Pinocchio aba vs kanegen rhs", err["aba"]))
                except Exception as exc:    # noqa: BLE001
                    row["pin"] = short_error(exc)
            rows.append(row)

    finally:
        shutil.rmtree(work, ignore_errors=True)

    # -- the 78-DOF seated human
    log("human13: kanegen")
    t0 = time.perf_counter()
    try:
        kg = kanegen.load("human13")
    except Exception as exc:    # noqa: BLE001 - recorded in the table
        rows.append({"model": "human13", "dof": 78, "kg": short_error(exc)})
        kg = None
    if kg is not None:
        setup.append(("human13", "kanegen load (bundled, compiled at install)",
                      time.perf_counter() - t0))
        desc = read_model(model_path("human13"))
        assert desc.coordinates == kg.coordinates
        q, u = random_state(desc, rng)
        row = {"model": "human13", "dof": kg.n, "kg": time_kanegen(kg, q, u, cfg),
               "lam": "not run (78 DOF)", "pydy": "not run (78 DOF)"}
        if not have_pin:
            row["pin"] = "not installed"
        else:
            log("human13: Pinocchio")
            try:
                err, row["pin"] = verify_and_time_pinocchio(kg, desc, q, u, cfg)
                verif.append(("human13", "Pinocchio crba vs kanegen M", err["M"]))
                verif.append(("human13", "Pinocchio nle vs -(kanegen F gravity+velocity)",
                              err["nle"]))
                verif.append(("human13", "Pinocchio aba vs kanegen rhs", err["aba"]))
                if "M_model_order" in err:
                    verif.append(("human13", "(info) Pinocchio crba with joints added in kanegen's "
                                  "non-depth-first body order", err["M_model_order"]))
            except Exception as exc:    # noqa: BLE001
                row["pin"] = short_error(exc)
        rows.append(row)

    report(rows, verif, setup, info, cfg, limit, time.perf_counter() - t_start, args)
    return 0


def report(rows, verif, setup, info, cfg, limit, wall, args):
    P = print
    P("# kanegen per-call benchmark\n")
    P(f"- date: {info['date']}")
    P(f"- machine: {info['cpu']}, nproc = {info['nproc']} ({info['platform']})")
    P(f"- load average at start: {info['load']}")
    P(f"- software: {info['versions']}")
    P(f"- timing: best of {cfg[1]} loops of >= {cfg[0]} s, one Python call each "
      f"(`{'--quick' if args.quick else 'full'}` run); SymPy derivation limit {limit:.0f} s; "
      f"BLAS threads {os.environ.get('OPENBLAS_NUM_THREADS')}\n")

    P("## Per-call time (µs)\n")
    P("kanegen M, F, rhs: the raw kernels `mass_matrix(q,p,t,out)`, `forcing(q,u,t,p,inputs,out)`, "
      "`rhs_inputs(t,x,p,inputs,out)` into preallocated arrays; Rhs(): the `kernels.Rhs(p)` "
      "callable (solve_ivp-style, allocates its result). lambdify rhs = (u, numpy.linalg.solve(M, "
      "F)); PyDy rhs: `f(x, t, p)` of the Cython backend.\n")
    P("| model | DOF | kanegen M | kanegen F | kanegen rhs | kanegen Rhs() | lambdify M | "
      "lambdify F | lambdify rhs | PyDy rhs | Pinocchio crba | Pinocchio nle | Pinocchio aba |")
    P("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        kg = r["kg"]
        if isinstance(kg, str):
            P(f"| {r['model']} | {r['dof']} | kanegen {kg} |" + " |" * 11)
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
        pin_ = r.get("pin")
        if isinstance(pin_, dict):
            pincols = [fmt_us(pin_["crba"]), fmt_us(pin_["nle"]), fmt_us(pin_["aba"])]
        else:
            pincols = [pin_ or "–", "", ""]
        P(f"| {r['model']} | {r['dof']} | {fmt_us(kg['M'])} | {fmt_us(kg['F'])} | "
          f"{fmt_us(kg['rhs'])} | {fmt_us(kg['Rhs'])} | " + " | ".join(lcols) + f" | {pcol} | "
          + " | ".join(pincols) + " |")
    if any("lam_alt" in r for r in rows):
        P(f"\n‡ `kanegen.derive.reference.kanes_method` took longer than {limit:.0f} s; lambdify of the "
          "PyDy-style KanesMethod derivation (the expressions PyDy compiles) instead.")

    P("\n## Ratios (same run)\n")
    P("| model | DOF | lambdify rhs / kanegen Rhs() | PyDy rhs / kanegen Rhs() | "
      "PyDy rhs / kanegen rhs (raw) | kanegen (M+F) / Pinocchio (crba+nle) | "
      "kanegen rhs / Pinocchio aba |")
    P("|---|---:|---:|---:|---:|---:|---:|")
    ratios = {}
    for r in rows:
        kg = r["kg"]
        if isinstance(kg, str):
            continue
        lam = r.get("lam_alt") if "lam_alt" in r else r.get("lam")
        lam_r = lam["rhs"] / kg["Rhs"] if isinstance(lam, dict) else None
        pyd = r.get("pydy")
        py_r = pyd["rhs"] / kg["Rhs"] if isinstance(pyd, dict) else None
        py_raw = pyd["rhs"] / kg["rhs"] if isinstance(pyd, dict) else None
        pin_ = r.get("pin")
        mf = kg["M+F"] / pin_["crba+nle"] if isinstance(pin_, dict) else None
        ab = kg["rhs"] / pin_["aba"] if isinstance(pin_, dict) else None
        ratios[r["model"]] = {"lam": lam_r, "lam_alt": "lam_alt" in r, "pydy": py_r,
                              "pydy_raw": py_raw, "mf": mf, "aba": ab}
        P(f"| {r['model']} | {r['dof']} | {fmt_ratio(lam_r)}{' ‡' if 'lam_alt' in r else ''} | "
          f"{fmt_ratio(py_r)} | {fmt_ratio(py_raw)} | {fmt_ratio(mf)} | {fmt_ratio(ab)} |")

    P("\n## Verification (max |difference| / max |reference|, same random state)\n")
    P("Pinocchio's joints are added depth-first, one per kanegen coordinate and of the same "
      "name; for the chains that is kanegen's order, for human13 (legs listed before the arms "
      "hanging off the upper torso) Pinocchio's v is a fixed permutation of kanegen's u, and the "
      "comparison maps one onto the other.\n")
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
    lam = [(m, v["lam"], v["lam_alt"]) for m, v in ratios.items() if v["lam"] is not None]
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
          f"{'MET' if h['mf'] <= 3 else 'NOT MET'} (ratio {fmt_ratio(h['mf'])}; "
          f"rhs / aba {fmt_ratio(h['aba'])})")
    else:
        P("- M + F within 3x of Pinocchio, 78-DOF tree: not measured (Pinocchio unavailable)")
    P(f"\nTotal wall time of this run: {wall:.0f} s")


if __name__ == "__main__":
    sys.exit(main())
