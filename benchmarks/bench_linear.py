"""Linear-analysis benchmark on the 78-DOF seated human: linearisation, modes, a 400-point FRF.

Baseline in the same run: the same FRF by a plain NumPy loop of dense complex solves on the
same matrices (what a user would write by hand).

    python3 benchmarks/bench_linear.py
"""
import os
import platform
import time

import numpy as np
from threadpoolctl import threadpool_limits

import kanegen
from kanegen.analysis import frf, modes


def best(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    model = kanegen.load("human13")
    f = np.linspace(0.5, 20.0, 400)
    out = "head@0.006,0,0.028.acceleration.z"
    with threadpool_limits(limits=1, user_api="blas"):
        t_lin = best(lambda: model.linearize())
        lin = model.linearize()
        t_modes = best(lambda: modes(lin))
        t_frf = best(lambda: frf(model, f, "ground_acceleration", out, lin=lin))
        b = lin.B[:, lin.inputs.index("ground_acceleration")]

        def naive():
            for fk in f:
                w = 2 * np.pi * fk
                np.linalg.solve(lin.K - w * w * lin.M + 1j * w * lin.C, b)
        t_naive = best(naive)
    total = t_lin + t_modes + t_frf
    print(f"# linear analysis, human13 (78 DOF) — {time.strftime('%Y-%m-%d')}, "
          f"{platform.processor() or 'cpu'}, {os.cpu_count()} cores, one BLAS thread\n")
    print("| step | time (s) |")
    print("|---|---|")
    print(f"| linearize (equilibrium + exact K, C, B) | {t_lin:.3f} |")
    print(f"| modes (undamped + complex, 156 states) | {t_modes:.3f} |")
    print(f"| FRF, 400 frequencies, seat -> head acceleration | {t_frf:.3f} |")
    print(f"| total | {total:.3f} |")
    print(f"| baseline: 400 dense complex solves in a NumPy loop | {t_naive:.3f} |")
    print(f"\nFRF / baseline = {t_frf / t_naive:.2f} (the FRF adds the output map and checks)")


if __name__ == "__main__":
    main()
