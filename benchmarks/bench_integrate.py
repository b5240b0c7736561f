#!/usr/bin/env python3
"""Time to simulate a record: the generated C integrator against LSODA, in the same run.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python3 benchmarks/bench_integrate.py

What a fit in ``kanegen diagnose`` does thousands of times: the model's response on the samples
of a record (``kanegen.simulation.integrate``), with the nonlinear kernels. "dopri" is the
Dormand-Prince 5(4) integrator generated into every model (templates/kg_integrate.h): one
Python call per record, every step ending on the next sample. "lsoda" is LSODA through
``scipy.integrate.odeint`` with the kernels' exact Jacobian, one Python callback per
right-hand side (the baseline: what the fits used before). Both at rtol 1e-8, atol 1e-10; the
table gives the largest difference between the two, relative to the motion.

Cases: a pendulum released from 1.2 rad (10 s at 200 Hz; large motion, no input), the 3-DOF
spherical pendulum ``chain(1)`` released from a tilt, and seed 002's seated trunk (5 DOF,
stiff joints) driven by a measured seat acceleration (6 s at 200 Hz: a sweep with noise,
linear between its samples, so its slope jumps at every sample). Best of 3 repeats.
"""
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_v, "1")


def best_of(fn, repeats=3):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def cases():
    import kanegen
    from kanegen.inputs import SampledInputs
    from kanegen.model import to_toml
    from kanegen.models import chain
    from kanegen.models.human import seat_sweep, variant_text
    folder = Path(tempfile.mkdtemp(prefix="bench-integrate-"))
    pend = kanegen.load("pendulum")
    t = np.arange(0, 10, 1 / 200)
    x = np.zeros(2)
    x[0] = 1.2
    yield "pendulum from 1.2 rad", pend, t, x, None
    path = folder / "chain1.toml"
    path.write_text(to_toml(chain(1).to_dict()))
    sph = kanegen.load(path)
    x = np.zeros(2 * sph.n)
    x[:sph.n] = 0.4
    yield "spherical pendulum (3 DOF)", sph, t, x, None
    path = folder / "trunk.toml"
    path.write_text(variant_text("trunk_chain"))
    trunk = kanegen.load(path)
    t = np.arange(0, 6, 1 / 200)
    rng = np.random.default_rng(1)
    seat = seat_sweep(t) + \
        0.3 * rng.standard_normal(len(t))
    pv = trunk.param_vector()
    x = np.concatenate([trunk.equilibrium(pv), np.zeros(trunk.n)])
    yield "seated trunk (5 DOF), measured seat input", trunk, t, x, \
        SampledInputs(t, {"ground_acceleration": seat})


def main():
    from kanegen.simulation import integrate
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {sys.version.split()[0]}; {time.strftime('%Y-%m-%d')}")
    print("| case | samples | dopri (ms) | rhs evaluations | lsoda (ms) | lsoda / dopri | "
          "max difference / motion |")
    print("|---|---|---|---|---|---|---|")
    for label, model, t, x, inputs in cases():
        pv = model.param_vector()
        td, rd = best_of(lambda: integrate(model, t, x, pv, inputs, linear=False,
                                           method="dopri"))
        tl, rl = best_of(lambda: integrate(model, t, x, pv, inputs, linear=False,
                                           method="lsoda"))
        motion = np.max(np.abs(rl.q - rl.q[0])) or 1.0
        diff = np.max(np.abs(rd.q - rl.q)) / motion
        print(f"| {label} | {len(t)} | {1e3 * td:.1f} | {rd.info['rhs_evaluations']} | "
              f"{1e3 * tl:.1f} | {tl / td:.1f} | {diff:.1e} |", flush=True)


def laws_table():
    """The trunk with a cubic lumbar spring and friction at the neck as a small-motion model:
    the exponential integrator (linear part exact, the laws' remainder held first-order,
    2 steps a sample) against the nonlinear kernels by the C integrator -- the trunk's
    kinematics are linear, so both describe the same system; difference relative to the
    motion, and how it falls with the steps per sample."""
    import kanegen
    import kanegen.inputs as V_inputs
    import kanegen.integrators as V_integrators
    import kanegen.simulation as V
    from kanegen.models.human import variant_text
    text = variant_text("trunk_chain").replace(
        'name = "human13_trunk_chain"', 'name = "trunk_laws"\neffects = ["gravity", '
        '"viscous_damping", "coulomb_friction", "cubic_stiffness"]').replace(
        'damping = "c_lumbar_z" }', 'damping = "c_lumbar_z", cubic_stiffness = 2.0e9 }').replace(
        'damping = "c_neck_upper_z" }', 'damping = "c_neck_upper_z", friction = 20.0, '
        'friction_velocity = 0.02 }')
    path = Path(tempfile.mkdtemp(prefix="bench-laws-")) / "trunk_laws.toml"
    path.write_text(text)
    m = kanegen.load(path)
    pv = m.param_vector()
    q0 = m.equilibrium(pv)
    t = np.arange(0, 3, 1 / 200)
    w = V_inputs.SampledInputs(t, {"ground_acceleration": 6.0 * np.sin(2 * np.pi * (2 + 1.5 * t) * t)})
    x0 = np.concatenate([q0, np.zeros(m.n)])
    t_full, full = best_of(lambda: V.integrate(m, t, x0, pv, w, linear=False))
    motion = np.max(np.abs(full.q - q0))
    print()
    print("| small-motion model with joint laws | steps a sample | time (ms) | C integrator, "
          "nonlinear kernels (ms) | max difference / motion |")
    print("|---|---|---|---|---|")
    default_substeps = V_integrators.EXPONENTIAL_SUBSTEPS
    for sub in (1, 2, 4, 8):
        V_integrators.EXPONENTIAL_SUBSTEPS = sub
        t_small, small = best_of(lambda: V.integrate(m, t, x0, pv, w, linear=True))
        V_integrators.EXPONENTIAL_SUBSTEPS = default_substeps
        print(f"| trunk, cubic lumbar spring + neck friction, {len(t)} samples | {sub} | "
              f"{1e3 * t_small:.1f} | {1e3 * t_full:.1f} | "
              f"{np.max(np.abs(small.q - full.q)) / motion:.1e} |", flush=True)


if __name__ == "__main__":
    main()
    laws_table()
