"""How long `kanegen diagnose` takes on records of test-rig size: 15,000 to 250,000 samples.

Two kinds of record, 0.5 % noise on every channel, fixed seeds:

* forced -- a chain of n masses on vertical springs and dampers (10 kg, 40 kN/m, 60 N s/m)
  on a shaker whose measured acceleration (a linear sweep 1 -> 20 Hz, 3 m/s^2) drives it,
  accelerometers on the masses, sampled at 1 kHz; a hardening cubic spring (4e9 N/m^3) in the
  first joint, or Coulomb friction (40 N) in the second, hidden. The model handed to diagnose
  has effects = ["viscous_damping"] (its dampers), so large_motion, gravity, coulomb_friction
  and cubic_stiffness are the candidates; or nothing wrong with the model, but every
  accelerometer read 5 ms late (the sensor candidates are tried when no physical one closes
  the gap);
* free -- the rotating rig of bench_diagnose.py (a table spun at 3 rad/s carrying a sprung
  slider and a hanging link) released from an offset, every coordinate measured at 4 kHz, its
  dampers hidden; the model is linear (effects = []), so all seven candidates apply.

Each row runs twice: "cold" with an empty build cache, "warm" with the builds cached. Times
are wall clock and the process's CPU time (both cores count), the machine otherwise idle.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python3 benchmarks/bench_diagnose_real.py [--rows 0,1]
"""
import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_diagnose import rig  # noqa: E402 -- the rotating rig of the small-record table

NOISE = 0.005


def chain(name, n, effects, hidden=None):
    """The shaker chain's model file: n masses, accelerometers a1..an; ``hidden`` adds the
    cubic spring (k3) at the first joint or the friction (Fc) at the second."""
    lines = [f'name = "{name}"', f"effects = {effects!r}".replace("'", '"'), "[parameters]",
             'm = { value = 10.0, unit = "kg" }', 'k = { value = 4.0e4, unit = "N/m" }',
             'c = { value = 60.0, unit = "N s/m" }', 'k3 = { value = 4.0e9, unit = "N/m^3" }',
             'Fc = { value = 40.0, unit = "N" }',
             "[ground_motion]", 'direction = "z"',
             "acceleration = { type = \"harmonic\", amplitude = 0.0, frequency = 1.0 }"]
    for i in range(1, n + 1):
        law = ', cubic_stiffness = "k3"' if hidden == "cubic" and i == 1 else \
            ', friction = "Fc", friction_velocity = 0.002' if hidden == "friction" and i == 2 \
            else ""
        lines += ["[[body]]", f'name = "m{i}"',
                  f'parent = "{"ground" if i == 1 else f"m{i - 1}"}"', 'joint = "prismatic"',
                  'axis = "z"', 'mass = "m"', "[body.dof]",
                  f'm{i}_tz = {{ stiffness = "k", damping = "c"{law} }}']
    for i in range(1, n + 1):
        lines += ["[[output]]", f'name = "a{i}"', f'body = "m{i}"',
                  'quantity = "acceleration"', 'axis = "z"']
    return "\n".join(lines) + "\n"


def forced_case(folder, n_dof, samples, channels, hidden):
    import kanegen
    from kanegen.measure import synthetic_measurement
    from kanegen.measure.diagnose.sensors import distort
    from kanegen.measure.files import write_measurement
    effect = {"cubic": "cubic_stiffness", "friction": "coulomb_friction",
              "delay": "sensor_delay"}[hidden]
    truth = folder / "truth.toml"
    truth.write_text(chain(f"shaker{n_dof}_truth", n_dof, ["viscous_damping"] + (
        [effect] if hidden != "delay" else []), hidden))
    model = folder / "shaker.toml"
    model.write_text(chain(f"shaker{n_dof}", n_dof, ["viscous_damping"]))
    t = np.arange(samples) / 1000.0
    sweep = 3.0 * np.sin(2 * np.pi * (t + 19.0 * t ** 2 / (2 * t[-1])))
    data = folder / "data.csv"
    names = [f"a{i}" for i in range(1, n_dof + 1)][:channels]
    if hidden != "delay":
        synthetic_measurement(kanegen.load(truth), t, names, {"ground_acceleration": sweep},
                              noise=NOISE, seed=11, path=data)
        return model, data, effect
    clean = synthetic_measurement(kanegen.load(truth), t, names, {"ground_acceleration": sweep})
    late = distort(clean.channels, {"sensor.delay": 0.005}, clean)
    rng = np.random.default_rng(11)
    noisy = {c: v + NOISE * np.std(v) * rng.standard_normal(len(v)) for c, v in late.items()}
    write_measurement(type(clean)("time", t, noisy, clean.inputs, str(data)), data)
    return model, data, effect


def free_case(folder, samples, n_dof=3):
    import kanegen
    from kanegen.measure import synthetic_measurement
    truth = folder / "truth.toml"
    truth.write_text(rig(n_dof, ["viscous_damping"], f"rig{n_dof}_truth"))
    model = folder / "rig.toml"
    model.write_text(rig(n_dof, [], f"rig{n_dof}"))
    m = kanegen.load(truth)
    t = np.arange(samples) / 4000.0
    x0 = {c: (0.03 if c.startswith("slider") else 0.2) for c in m.coordinates}
    data = folder / "data.csv"
    synthetic_measurement(m, t, list(m.coordinates), x0=x0, noise=NOISE, seed=12, path=data)
    return model, data, "viscous_damping"


def timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


ROWS = [("forced", 3, 15_000, 2, "cubic"), ("forced", 3, 60_000, 3, "cubic"),
        ("forced", 5, 250_000, 5, "friction"), ("free", 3, 15_000, 3, None),
        ("free", 3, 60_000, 3, None), ("forced", 3, 60_000, 3, "delay"),
        ("free", 5, 250_000, 5, None)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", help="comma-separated row numbers (0-based)")
    args = ap.parse_args()
    rows = [ROWS[int(k)] for k in args.rows.split(",")] if args.rows else ROWS
    base = Path(tempfile.mkdtemp(prefix="bench-diagnose-real-"))
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {sys.version.split()[0]}; {time.strftime('%Y-%m-%d')}")
    print("| record | DOF | samples | channels | candidates | hidden | cold wall (s) | "
          "cold CPU (s) | warm wall (s) | warm CPU (s) | simulations | verdict | "
          "error before -> after |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    from kanegen.measure.diagnose import diagnose
    for k, (kind, n, samples, channels, hidden) in enumerate(rows):
        folder = base / f"row{k}"
        folder.mkdir()
        os.environ["KANEGEN_CACHE"] = str(folder / "kanegen-cache")
        model, data, effect = (forced_case(folder, n, samples, channels, hidden)
                               if kind == "forced" else free_case(folder, samples, n))
        cold, t_cold, c_cold = timed(lambda: diagnose(model, data, cache_dir=folder / "cache"))
        d, t_warm, c_warm = timed(lambda: diagnose(model, data, cache_dir=folder / "cache"))
        best = d.best
        tried = len(d.candidates) + len(d.not_supported)
        print(f"| {kind} | {n} | {samples:,} | {channels} | {tried} | {effect} | {t_cold:.0f} | "
              f"{c_cold:.0f} | {t_warm:.0f} | {c_warm:.0f} | {d.simulations} | {d.verdict} | "
              f"{d.baseline['error']:.3f} -> {best.error if best else float('nan'):.4f} |",
              flush=True)


if __name__ == "__main__":
    main()
