"""What the Python call path adds to one right-hand side evaluation (issue 13: under 0.5 us).

The C time of one rhs is taken from ``rhs_trajectory`` over many states (one C loop, no Python
per state); the callables are timed on the same state in the same run, thread CPU time (other
work on the machine's second core does not count), best of five rounds:

* ``Rhs()`` -- ``model.rhs_function()``, the solve_ivp callable;
* ``model.rhs(t, x)`` -- defaults and the model's own time laws;
* ``model.rhs(t, x, p)`` -- a parameter array given (read in place, inputs from the time laws).

"net" subtracts the timing loop's own cost (an empty lambda, measured in the same run): what a
caller pays beyond the C.

    python3 benchmarks/bench_call_overhead.py [--models chain4 human13]
"""
import argparse
import os
import platform
import sys
import time

import numpy as np


def per_call(fn, rounds=5, calls=50_000):
    for _ in range(1000):
        fn()
    best = np.inf
    for _ in range(rounds):
        t0 = time.thread_time()
        for _ in range(calls):
            fn()
        best = min(best, (time.thread_time() - t0) / calls)
    return best * 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", nargs="*", default=["chain4", "human13"])
    args = ap.parse_args()
    import kanegen
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{sys.version.split()[0]}, kanegen {kanegen.__version__}; {time.strftime('%Y-%m-%d %H:%M')}; "
          f"load {os.getloadavg()[0]:.2f}; thread CPU us per call, best of 5")
    loop = per_call(lambda: None)
    print(f"(the timing loop itself: {loop:.3f} us a call)")
    print("| model | DOF | C rhs | Rhs() | net overhead | model.rhs(t, x) | net overhead | model.rhs(t, x, p) | net overhead |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.models:
        m = kanegen.load(name)
        n2 = 2 * m.n
        p = m.param_vector()
        x = np.zeros(n2)
        x[:m.n] = 0.05
        N = 20_000
        X = np.repeat(x[None, :], N, axis=0)
        w = np.repeat(m.input_vector(0.0, p)[None, :], N, axis=0)
        out = np.empty_like(X)
        best = np.inf
        for _ in range(5):
            t0 = time.thread_time()
            m.kernels.rhs_trajectory(np.zeros(N), X, p, w, out)
            best = min(best, (time.thread_time() - t0) / N)
        c = best * 1e6
        f = m.rhs_function()
        r = per_call(lambda: f(0.0, x))
        d = per_call(lambda: m.rhs(0.0, x))
        g = per_call(lambda: m.rhs(0.0, x, p))
        print(f"| {name} | {m.n} | {c:.2f} | {r:.2f} | {r - c - loop:+.2f} | {d:.2f} | "
              f"{d - c - loop:+.2f} | {g:.2f} | {g - c - loop:+.2f} |", flush=True)


if __name__ == "__main__":
    main()
