#!/usr/bin/env python3
"""Reading a large measurement CSV: the streaming reader against a line-by-line reader.

    python3 benchmarks/bench_measurement.py            # 20 MB and 200 MB files
    python3 benchmarks/bench_measurement.py --sizes 20  # quick

Each row: one read of a time-domain record of chain4 (12 angle channels, 1 kHz, 9 significant
digits per value) by ``kanegen.measure.read_measurement`` in a fresh process: wall time,
the process's CPU time and its peak memory (ru_maxrss). The baseline, measured in the same
run on the smallest file, is the line-by-line reader kanegen had before (Python's csv module
and one float() per cell, every row kept as a list), which the ratio column compares against
(per MB read).
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
import numpy as np
import kanegen
from kanegen.measure import read_measurement
model = kanegen.load("chain4")
path, how = sys.argv[1], sys.argv[2]
c0, w0 = time.process_time(), time.perf_counter()
if how == "streaming":
    data = read_measurement(path, model)
    n = len(data.x)
else:   # the reader kanegen had before: csv rows as lists, one float() per cell
    import csv
    with open(path) as fh:
        rows = [r for r in csv.reader(fh.read().splitlines()) if r]
    arr = np.array([[float(c) for c in r] for r in rows[1:]])
    n = arr.shape[0]
print(json.dumps({"wall": time.perf_counter() - w0, "cpu": time.process_time() - c0, "rows": n,
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def write_record(path: Path, megabytes: float):
    import numpy as np

    import kanegen
    model = kanegen.load("chain4")
    cols = model.coordinates
    rng = np.random.default_rng(1)
    header = "t," + ",".join(cols) + "\n"
    row_bytes = 14 * (len(cols) + 1)   # 9 significant digits, sign, point, comma
    rows = int(megabytes * 1e6 / row_bytes)
    with open(path, "w") as fh:
        fh.write(header)
        block = 100_000
        for start in range(0, rows, block):
            k = np.arange(start, min(start + block, rows))
            vals = 0.05 * np.sin(np.outer(k * 1e-3, np.arange(1, len(cols) + 1))) + \
                1e-4 * rng.standard_normal((len(k), len(cols)))
            t = k * 1e-3
            np.savetxt(fh, np.column_stack([t, vals]), fmt="%.9g", delimiter=",")
    return rows


def run(path, how):
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), how], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="*", type=float, default=[20, 200], help="file sizes, MB")
    args = ap.parse_args()
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as tmp:
        files = {}
        for mb in args.sizes:
            path = Path(tmp) / f"rec{mb:g}.csv"
            write_record(path, mb)
            files[mb] = path
        smallest = min(files)
        base = run(files[smallest], "line-by-line")
        base_mb = files[smallest].stat().st_size / 1e6
        print(f"{'reader':<14} {'MB':>7} {'rows':>9} {'wall s':>8} {'cpu s':>8} {'peak MB':>8} "
              f"{'cpu/MB vs baseline':>19}")
        print(f"{'line-by-line':<14} {base_mb:>7.1f} {base['rows']:>9d} {base['wall']:>8.2f} "
              f"{base['cpu']:>8.2f} {base['peak_mb']:>8.0f} {1.0:>19.2f}")
        for path in files.values():
            size = path.stat().st_size / 1e6
            r = run(path, "streaming")
            ratio = (r["cpu"] / size) / (base["cpu"] / base_mb)
            print(f"{'streaming':<14} {size:>7.1f} {r['rows']:>9d} {r['wall']:>8.2f} "
                  f"{r['cpu']:>8.2f} {r['peak_mb']:>8.0f} {ratio:>19.2f}")


if __name__ == "__main__":
    main()
