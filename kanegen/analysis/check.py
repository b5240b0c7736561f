"""A verification ladder a user can run on any compiled model (``kanegen check MODEL``).

Each rung is an independent truth about the equations, not the code compared with itself:

1. the mass matrix is symmetric positive definite at random states;
2. the exact (complex-step) Jacobian of the rhs agrees with central finite differences;
3. energy balance: over a simulated motion, the change of kinetic + gravity + spring energy
   equals the work of the non-conservative generalized forces (dampers, friction, the model's
   [[generalized_force]] elements, loads, base motion) -- Kane's velocity-product terms do no
   work;
4. the linearised model and the nonlinear model agree at small amplitude: their difference,
   relative to the amplitude, falls at least 5x from amplitude 1e-3 to 1e-4 (second order:
   10x) and is below 1e-2 at 1e-4; at an unstable equilibrium the rung fails (the two motions
   part exponentially, whatever the amplitude);
5. optionally (``reference=True``, small models), M and F equal SymPy's own ``KanesMethod``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# a generalized force (an expression of q and u) is counted by its work: non-conservative in
# general, and its potential, when it has one, is not in the generated spring energy
NONCONSERVATIVE = ("damper", "friction", "quadratic_damper", "generalized", "applied",
                   "base_motion")


@dataclass
class Rung:
    name: str
    passed: bool
    value: float
    tolerance: float
    detail: str = ""


def _lowest_frequency(lin) -> float:
    """Lowest non-zero undamped natural frequency (Hz), 1 Hz if there is none."""
    f = np.sort(lin.undamped_modes()[0])
    return float(f[f > 1e-6][0]) if np.any(f > 1e-6) else 1.0


def _random_state(model, rng, scale=0.3):
    q0 = model.equilibrium()
    return q0 + scale * rng.normal(size=model.n), scale * rng.normal(size=model.n)


def check(model, reference_description=None, seed=0) -> list:
    """Run the ladder on a CompiledModel; returns a list of :class:`Rung`."""
    rng = np.random.default_rng(seed)
    rungs = []
    # 1. mass matrix
    worst_sym, min_eig = 0.0, np.inf
    for _ in range(5):
        q, _ = _random_state(model, rng)
        M = model.mass_matrix(q)
        worst_sym = max(worst_sym, np.abs(M - M.T).max() / np.abs(M).max())
        min_eig = min(min_eig, np.linalg.eigvalsh(0.5 * (M + M.T)).min() / np.abs(M).max())
    rungs.append(Rung("mass matrix symmetric positive definite",
                      worst_sym < 1e-12 and min_eig > 0, worst_sym, 1e-12,
                      f"asymmetry {worst_sym:.1e}, smallest eigenvalue / largest entry "
                      f"{min_eig:.2e}"))
    # 2. Jacobian vs finite differences
    q, u = _random_state(model, rng, 0.1)
    x = np.concatenate([q, u])
    J = model.jacobian(0.1, x)
    cols = rng.choice(2 * model.n, min(8, 2 * model.n), replace=False)
    err = 0.0
    for j in cols:
        h = 1e-6 * max(1.0, abs(x[j]))
        dx = np.zeros_like(x)
        dx[j] = h
        fd = (model.rhs(0.1, x + dx) - model.rhs(0.1, x - dx)) / (2 * h)
        err = max(err, np.abs(fd - J[:, j]).max() / max(np.abs(J).max(), 1e-300))
    rungs.append(Rung("exact Jacobian = finite differences", err < 1e-5, err, 1e-5,
                      f"largest relative difference {err:.1e} over {len(cols)} columns"))
    # 3. energy balance
    has_prescribed = any(k in model.kinds for k in ("euler", "centrifugal", "coriolis"))
    lin = model.linearize()
    f_low = _lowest_frequency(lin)
    if has_prescribed:
        rungs.append(Rung("energy balance", True, 0.0, 0.0,
                          "skipped: prescribed motions exchange energy with the drive"))
    else:
        rungs.append(_energy_rung(model, rng, f_low))
    # 4. linear vs nonlinear at small amplitude
    rungs.append(_small_amplitude_rung(model, rng, lin, f_low))
    # 5. SymPy KanesMethod
    if reference_description is not None:
        from ..derive.reference import lambdified
        M_ref, F_ref = lambdified(reference_description)
        p = model.param_vector()
        worst = 0.0
        for _ in range(3):
            q, u = _random_state(model, rng)
            t = float(rng.uniform(0, 1))
            w = model.input_vector(t, p)[:len(model.inputs)]
            M, F = model.mass_matrix(q, p, t), model.forcing(q, u, t, p, w)
            worst = max(worst, np.abs(M - M_ref(q, p, t)).max() / np.abs(M).max(),
                        np.abs(F - F_ref(q, u, t, p, w)).max() / max(np.abs(F).max(), 1e-300))
        rungs.append(Rung("M, F = SymPy KanesMethod", worst < 1e-10, worst, 1e-10,
                          f"largest relative difference {worst:.1e}"))
    return rungs


def _energy_rung(model, rng, f_low):
    from scipy.integrate import solve_ivp
    t_end = min(3.0 / f_low, 3.0)
    q, u = _random_state(model, rng, 0.05)
    n = model.n
    kinds = [k for k in NONCONSERVATIVE if k in model.kinds]

    def augmented(t, y):  # state and the work of the non-conservative forces, integrated together
        x = y[:-1]
        terms = model.forcing_terms(x[:n], x[n:], t)
        power = sum(terms[k] @ x[n:] for k in kinds)
        return np.append(model.rhs(t, x), power)
    y0 = np.concatenate([q, u, [0.0]])
    t = np.linspace(0, t_end, 101)
    sol = solve_ivp(augmented, (0, t_end), y0, method="LSODA", t_eval=t, rtol=1e-10, atol=1e-12)
    parts = [model.energy(y[:n], y[n:2 * n], t=tk) for tk, y in zip(sol.t, sol.y.T, strict=False)]
    E = np.array([e["total"] for e in parts])
    T = np.array([e["kinetic"] for e in parts])
    work = sol.y[-1]
    # relative to the energy that changed form during the motion (kinetic energy swing)
    scale = max(np.ptp(T), np.abs(work).max(), 1e-300)
    err = np.abs(E - E[0] - work).max() / scale
    return Rung("energy balance (change of energy = work of non-conservative forces)",
                bool(err < 1e-6), float(err), 1e-6,
                f"largest imbalance {err:.1e} of the energy exchanged over {t_end:.3g} s")


SMALL_AMPLITUDES = (1e-4, 1e-3)
RATIO_MAX = 0.2      # relative difference at 1e-4 / at 1e-3: second order gives 0.1
RELATIVE_MAX = 1e-2  # relative difference at 1e-4
EXACT = 1e-8         # below this at 1e-3, linear and nonlinear are the same equations


def _small_amplitude_rung(model, rng, lin, f_low):
    from ..simulation import simulate
    from .modes import stability
    name = "linear = nonlinear at small amplitude"
    st = stability(lin)
    if len(st["unstable"]):
        return Rung(name, False, st["growth_rate"], 0.0,
                    f"equilibrium unstable: growth rate {st['growth_rate']:.3g} 1/s (the linear "
                    "and nonlinear motions part exponentially at any amplitude: no small-"
                    "amplitude agreement to check)")
    t_end = min(2.0 / f_low, 3.0)
    t = np.linspace(0, t_end, 201)
    direction = rng.normal(size=model.n)
    errs = []
    quiet = np.zeros(len(model.inputs))   # free motion: the model's own loads switched off
    for amp in SMALL_AMPLITUDES:
        x0 = np.concatenate([lin.q0 + amp * direction, np.zeros(model.n)])
        a = simulate(model, (0, t_end), x0=x0, t_eval=t, linear=False, rtol=1e-11, atol=1e-14,
                     method="LSODA", inputs=lambda tk: quiet)
        b = simulate(model, (0, t_end), x0=x0, t_eval=t, linear=True, rtol=1e-11, atol=1e-14,
                     method="LSODA", inputs=lambda tk: quiet)
        errs.append(float(np.abs(a.q - b.q).max() / amp))
    # the difference, relative to the amplitude, is O(amplitude): it must fall with the
    # amplitude as the second order predicts and be small at the smallest one; a real mismatch
    # between the two forms (or motions that part) would not
    ratio = errs[0] / errs[1] if errs[1] > 0 else 0.0
    exact = errs[1] < EXACT
    ok = exact or (ratio < RATIO_MAX and errs[0] < RELATIVE_MAX)
    detail = (f"relative difference {errs[0]:.1e} at 1e-4, {errs[1]:.1e} at 1e-3"
              + (f" (below {EXACT:.0e}: the same equations)" if exact else
                 f": falls {1 / ratio if ratio else np.inf:.3g}x with the amplitude (second "
                 f"order: 10x; needs >= {1 / RATIO_MAX:.3g}x and < {RELATIVE_MAX:.0e} at 1e-4)"))
    return Rung(name, bool(ok), float(ratio), RATIO_MAX, detail)
