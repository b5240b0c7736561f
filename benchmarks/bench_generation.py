"""Generation benchmark: derive + generate + compile time and peak memory against DOF.

The compile is split into its two parts: the real kernels (what loading and simulating a model
compiles) and the complex-step copy (compiled when a derivative is first asked for); each with
its compiler CPU time (the compiler's own processes) beside wall time. "cold build CPU" is
derive + generate + the real part, the CPU time of a model's first load.

Models: n-link 3D chains (spherical joints, 3n DOF) and the 78-DOF seated human. Baseline, in
the same run: plain SymPy ``KanesMethod.kanes_equations`` + ``lambdify`` of M and F on the same
model (kanegen.derive.reference), stopped after a timeout. Each measurement runs in a fresh process so
peak memory (max RSS) is that stage's own; the build cache is a fresh temporary folder.

    python3 benchmarks/bench_generation.py [--chains 1 2 4 8] [--timeout 300] [--no-human]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

WORKER = r"""
import json, os, resource, sys, time, tempfile
from pathlib import Path
kind, n, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
from kanegen.model import read_model, to_toml
tmp = Path(tempfile.mkdtemp())
if kind == "chain":
    from kanegen.models import chain
    path = tmp / f"chain{n}.toml"
    path.write_text(to_toml(chain(n).to_dict()))
else:
    from kanegen.models import model_path
    path = model_path("human13")
out = {}
t0 = time.perf_counter()
desc = read_model(path)
if mode == "kanegen":
    from kanegen.derive.kane import derive
    from kanegen.codegen import generate
    from kanegen.build import build_folder
    def children_cpu():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime
    t1, c1 = time.perf_counter(), time.process_time(); eqs = derive(desc)
    out["derive_s"], out["derive_cpu"] = time.perf_counter() - t1, time.process_time() - c1
    t1, c1 = time.perf_counter(), time.process_time(); folder = generate(desc, tmp / "gen", eqs)
    out["generate_s"], out["generate_cpu"] = time.perf_counter() - t1, time.process_time() - c1
    for part in ("real", "complex"):
        t1, c1 = time.perf_counter(), children_cpu(); build_folder(folder, part)
        out[f"{part}_s"], out[f"{part}_cpu"] = time.perf_counter() - t1, children_cpu() - c1
    out["compile_s"] = out["real_s"] + out["complex_s"]
    out["cold_cpu"] = out["derive_cpu"] + out["generate_cpu"] + out["real_cpu"]
else:
    import sympy as sp
    from kanegen.derive.reference import kanes_method
    t1 = time.perf_counter(); M, F, qs, us, ps, t, w = kanes_method(desc)
    out["derive_s"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    sp.lambdify([qs, ps, t], M, "numpy"); sp.lambdify([qs, us, t, ps, w], F, "numpy")
    out["generate_s"] = time.perf_counter() - t1
    out["compile_s"] = 0.0
out["total_s"] = time.perf_counter() - t0
self_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
child_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
out["peak_MiB"] = max(self_rss, child_rss) / 1024.0
out["dof"] = len(desc.coordinates)
print("RESULT" + json.dumps(out))
"""


def run(kind, n, mode, timeout):
    env = dict(os.environ, KANEGEN_CACHE=tempfile.mkdtemp(prefix="kg-bench-cache-"))
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", WORKER, kind, str(n), mode],
                              capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return {"timeout": True, "total_s": time.perf_counter() - t0}
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT"):
            return json.loads(line[6:])
    return {"error": (proc.stderr or proc.stdout)[-300:]}


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def fmt(r, key):
    if r.get("timeout"):
        return f"> {r['total_s']:.0f} (timeout)" if key == "total_s" else "-"
    if "error" in r:
        return "error"
    return f"{r[key]:.1f}" if key != "peak_MiB" else f"{r[key]:.0f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chains", type=int, nargs="*", default=[1, 2, 3, 4, 6, 8])
    ap.add_argument("--timeout", type=float, default=300.0, help="baseline timeout (s)")
    ap.add_argument("--baseline-max", type=int, default=4,
                    help="largest chain tried with plain SymPy (larger ones only time out)")
    ap.add_argument("--no-human", action="store_true")
    args = ap.parse_args()
    print(f"# generation benchmark — {time.strftime('%Y-%m-%d')}, {cpu_name()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}")
    print()
    print("| model | DOF | kanegen derive s | generate s | compile real s (CPU) "
          "| compile complex s (CPU) | cold build CPU s | total s | peak MiB "
          "| SymPy Kane+lambdify total s | peak MiB | speed-up |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    cases = [("chain", n) for n in args.chains] + ([] if args.no_human else [("human", 13)])
    for kind, n in cases:
        k = run(kind, n, "kanegen", 3600)
        if kind == "chain" and n <= args.baseline_max:
            b = run(kind, n, "sympy", args.timeout)
        elif kind == "human":
            b = run(kind, n, "sympy", args.timeout)
        else:
            b = {"skipped": True}
        label = f"chain{n}" if kind == "chain" else "human13"
        dof = k.get("dof", 3 * n if kind == "chain" else 78)
        if b.get("skipped"):
            base, bmem, speed = "not run (grows past the timeout)", "-", "-"
        else:
            base, bmem = fmt(b, "total_s"), fmt(b, "peak_MiB")
            if "total_s" in k and "total_s" in b:
                speed = (f"> {b['total_s'] / k['total_s']:.0f}x" if b.get("timeout")
                         else f"{b['total_s'] / k['total_s']:.1f}x")
            else:
                speed = "-"
        parts = " | ".join(f"{fmt(k, f'{part}_s')} ({fmt(k, f'{part}_cpu')})"
                           for part in ("real", "complex"))
        print(f"| {label} | {dof} | {fmt(k, 'derive_s')} | {fmt(k, 'generate_s')} | {parts} | "
              f"{fmt(k, 'cold_cpu')} | {fmt(k, 'total_s')} | {fmt(k, 'peak_MiB')} | {base} | "
              f"{bmem} | {speed} |", flush=True)


if __name__ == "__main__":
    main()
