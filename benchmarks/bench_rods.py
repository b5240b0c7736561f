"""Rod chains (seed 001): generation time vs rods and modes, compile time, receptance sweep.

    python3 benchmarks/bench_rods.py [--quick]

Table 1: derive (Kane, SymPy) + generate (C text) time for n rods x N modes per field
(axial field; in-plane doubles the coordinates), and the size of the generated header.
Table 2: compile time of a few of them (the C compiler, -O2, double + complex instantiation).
Table 3: a 1000-point receptance sweep (one complex solve per frequency) against a baseline
measured in the same run: 1000 numpy solves of a random complex system of the same size.
Table 4: rhs per call of the bundled rod_chain3 (36 DOF) compiled at -O2 (as bundled) and with
the -O1 pragma that headers above 200 kB carry.
"""
import argparse
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from kanegen import codegen
from kanegen.analysis import flexibility as fx
from kanegen.build import build_folder
from kanegen.codegen import generate
from kanegen.derive.kane import derive
from kanegen.loader import compiled_from_folder
from kanegen.model import model_from_dict
from kanegen.models.rods import rod_chain


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    rods = (1, 2, 3, 5) if not args.quick else (1, 2)
    modes = (1, 5, 10, 20) if not args.quick else (1, 5)
    tmp = Path(tempfile.mkdtemp(prefix="kanegen-bench-rods-"))
    print("Table 1: derive + generate (s) and generated header (kB), axial field")
    print(f"{'rods':>5} {'modes':>6} {'DOF':>5} {'derive':>8} {'generate':>9} {'header kB':>10}")
    folders = {}
    for n in rods:
        for N in modes:
            d = rod_chain(n, modes=N, fields="axial", name=f"bench_rods{n}_{N}").to_dict()
            m = model_from_dict(d)
            t0 = time.perf_counter()
            eqs = derive(m)
            t1 = time.perf_counter()
            folder = generate(m, tmp, eqs)
            t2 = time.perf_counter()
            size = (folder / f"{m.name}_model.h").stat().st_size / 1024
            folders[(n, N)] = folder
            print(f"{n:>5} {N:>6} {eqs.n:>5} {t1 - t0:8.2f} {t2 - t1:9.2f} {size:10.0f}", flush=True)
    print("\nTable 2: compile (s)")
    picks = [(2, 5), (3, 10), (5, 20)] if not args.quick else [(2, 5)]
    compiled = {}
    for key in picks:
        t0 = time.perf_counter()
        build_folder(folders[key], "complex")      # both parts, timed together
        compiled[key] = compiled_from_folder(folders[key])
        print(f"{key[0]} rods x {key[1]} modes ({compiled[key].n} DOF): {time.perf_counter() - t0:.1f}")
    print("\nTable 3: 1000-point receptance sweep")
    print(f"{'model':>18} {'DOF':>5} {'sweep s':>8} {'baseline s':>11} {'ratio':>6}")
    f = np.linspace(1.0, 2000.0, 1000)
    with threadpool_limits(1):
        for key, model in compiled.items():
            lin = model.linearize()
            t0 = time.perf_counter()
            fx.receptance(model, f, (f"rod{key[0]}", float(lin.q0[0] * 0 + 0.4)), "F", lin=lin)
            t_sweep = time.perf_counter() - t0
            n = model.n
            rng = np.random.default_rng(0)
            Am = rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))
            b = rng.normal(size=n) + 0j
            t0 = time.perf_counter()
            for _ in range(1000):
                np.linalg.solve(Am, b)
            t_base = time.perf_counter() - t0
            print(f"{f'{key[0]} rods x {key[1]}':>18} {n:>5} {t_sweep:8.3f} {t_base:11.3f} "
                  f"{t_sweep / t_base:6.2f}")
    print("\nTable 4: rod_chain3 rhs per call (us), -O2 vs the -O1 pragma")
    from kanegen.model import read_model
    from kanegen.models import model_path
    model = read_model(model_path("rod_chain3"))
    eqs = derive(model)
    times = {}
    for label, limit in (("-O2", codegen.LARGE_EXPLICIT_HEADER), ("-O1", 1000)):
        codegen.LARGE_EXPLICIT_HEADER = limit
        folder = generate(model, tmp / label.strip("-"), eqs)
        build_folder(folder, "complex")
        compiled = compiled_from_folder(folder)
        x, pv = np.zeros(2 * compiled.n), compiled.param_vector()
        inp, out = np.zeros(1), np.empty(2 * compiled.n)
        k = compiled.kernels
        times[label] = min(timeit.repeat(lambda: k.rhs_inputs(0.0, x, pv, inp, out),
                                         number=2000, repeat=5)) / 2000 * 1e6
    print(f"-O2 {times['-O2']:.1f}   -O1 {times['-O1']:.1f}   ratio {times['-O1'] / times['-O2']:.2f}")


if __name__ == "__main__":
    main()
