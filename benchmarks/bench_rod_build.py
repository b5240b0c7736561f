"""The cold build of a rod chain, part by part: derive (Kane's equations, SymPy), generate (the
C text and the equations listing), compile (the real kernels; the complex-step copy is built
only when a derivative is first asked for). Issue 13's target: the 100-DOF chain (5 rods x 20
axial modes) in under 20 s.

    python3 benchmarks/bench_rod_build.py [--rods 5] [--modes 20] [--fields axial]

Wall and CPU time of each part (the compiler's CPU from the child-process accounting), in an
empty build cache; the machine otherwise idle.
"""
import argparse
import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rods", type=int, default=5)
    ap.add_argument("--modes", type=int, default=20)
    ap.add_argument("--fields", default="axial", choices=["axial", "in_plane"])
    args = ap.parse_args()
    os.environ["KANEGEN_CACHE"] = tempfile.mkdtemp(prefix="bench-rod-build-cache-")
    from kanegen.build import build_folder
    from kanegen.codegen import generate
    from kanegen.derive.kane import derive
    from kanegen.models.rods import rod_chain
    name = f"rods{args.rods}x{args.modes}"
    desc = rod_chain(args.rods, modes=args.modes, fields=args.fields, name=name).describe()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {sys.version.split()[0]}; {time.strftime('%Y-%m-%d')}")
    print("| part | wall (s) | CPU (s) |")
    print("|---|---|---|")
    total = [0.0, 0.0]

    def timed(label, fn, child=False):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0 + (r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        total[0] += wall
        total[1] += cpu
        print(f"| {label} | {wall:.1f} | {cpu:.1f} |", flush=True)
        return out
    eqs = timed("derive", lambda: derive(desc))
    folder = timed("generate", lambda: generate(desc, Path(tempfile.mkdtemp()), eqs))
    timed("compile (real kernels)", lambda: build_folder(folder, "real"))
    header = sum(p.stat().st_size for p in Path(folder).glob("*_model.h")) / 1000
    print(f"| total, {eqs.n} DOF, header {header:.0f} kB | {total[0]:.1f} | {total[1]:.1f} |")


if __name__ == "__main__":
    main()
