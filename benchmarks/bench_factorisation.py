"""The mass-matrix path of the rhs: models whose accelerations come from M du/dt = F, M
factorised along the coordinate tree (templates/kg_tree.h's L^T D L), not from the
articulated-body algorithm -- the rod chains (explicit equations) and rigid trees with a
prescribed motion whose forcing leaves a velocity-product kind out.

Per model, µs per call of one Python call (best of 7 loops of >= 0.2 s), thread CPU time and
wall: rhs, and mass_matrix + forcing (what the rhs computes before it factorises; two Python
calls) -- the baseline in the same run: a change to the factorisation moves the ratio
rhs / (M + F) and nothing else. Before timing, the rhs is checked against LAPACK's solve of
M du/dt = F (1e-10).

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python3 benchmarks/bench_factorisation.py
"""
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def per_call(fn, min_seconds=0.2, repeats=7):
    """(thread CPU µs, wall µs) per call: the best of ``repeats`` loops of >= min_seconds."""
    n = 1
    while True:        # calibrate the loop on thread CPU time
        c0 = time.thread_time()
        for _ in range(n):
            fn()
        if time.thread_time() - c0 >= min_seconds:
            break
        n *= 2
    best_c, best_w = np.inf, np.inf
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        for _ in range(n):
            fn()
        best_c = min(best_c, (time.thread_time() - c0) / n)
        best_w = min(best_w, (time.perf_counter() - w0) / n)
    return 1e6 * best_c, 1e6 * best_w


def models():
    from test_articulated import ALL_JOINTS

    import kanegen
    out = [("rod_chain2", kanegen.load("rod_chain2")), ("rod_chain3", kanegen.load("rod_chain3"))]
    # the branched tree of every joint type, its tail spun at a prescribed rate and its
    # Coriolis terms left out: the forcing is no longer one Newton-Euler pass
    folder = Path(tempfile.mkdtemp(prefix="bench-factorisation-"))
    text = ALL_JOINTS.replace('name = "all_joints"', 'name = "all_joints_nc"\neffects = ['
                              '"large_motion", "gravity", "centrifugal", "viscous_damping", '
                              '"coulomb_friction", "cubic_stiffness"]')
    text += '[body.dof]\ntail_rz = { prescribed = { type = "constant_rate", rate = 2.0 } }\n'

    (folder / "all_joints_nc.toml").write_text(text)
    out.append(("branched tree, prescribed spin, Coriolis off", kanegen.load(
        folder / "all_joints_nc.toml")))
    return out


def main():
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {sys.version.split()[0]}; {time.strftime('%Y-%m-%d')}; µs per call, "
          "thread CPU (wall)")
    print("| model | DOF | rhs | M + F | rhs / (M + F), CPU |")
    print("|---|---|---|---|---|")
    rng = np.random.default_rng(1)
    for label, m in models():
        p = m.param_vector()
        q, u = rng.normal(0, 0.01, m.n), rng.normal(0, 0.1, m.n)
        x, t = np.r_[q, u], 0.3
        w = m.input_vector(t, p)
        M, F = m.mass_matrix(q, p, t), m.forcing(q, u, t, p, w)
        dx = m.rhs(t, x, p, w)
        err = np.abs(dx[m.n:] - np.linalg.solve(M, F)).max() / np.abs(dx[m.n:]).max()
        assert err < 1e-10, (label, err)
        rhs = per_call(lambda: m.rhs(t, x, p, w))
        mf = per_call(lambda: (m.mass_matrix(q, p, t), m.forcing(q, u, t, p, w)))
        print(f"| {label} | {m.n} | {rhs[0]:.2f} ({rhs[1]:.2f}) | {mf[0]:.2f} "
              f"({mf[1]:.2f}) | {rhs[0] / mf[0]:.2f} |", flush=True)


if __name__ == "__main__":
    main()
