"""Stage 6, simulation: the model's time response from the compiled kernels, one layer for
everything that integrates.

:func:`simulate` is the user's entry point (named coordinates, parameter overrides, a time span
or sample times) and :func:`integrate` the same engine for a fit (a state array and a parameter
vector, on the samples of a record). The method:

* ``"exact"``: the small-oscillation model on a uniform grid, solved by one matrix exponential
  (a first-order hold is exact for inputs linear between samples);
* ``"exponential"``: the small-oscillation model with nonlinear joint laws (friction, cubic
  springs, quadratic dampers, backlash, bilinear springs; :mod:`kanegen.joint_laws`) by an
  exponential integrator in C: linear part exact, the laws held first-order;
* ``"dopri"``: the generated Dormand-Prince 5(4) integrator in C, every step ending on a sample;
* ``"lsoda"``: LSODA (``scipy.integrate.odeint``) with the kernels' exact Jacobian, for inputs
  given as Python callables and as the fallback when "dopri" meets a stiff system;
* ``"auto"`` (default): for a small-motion model the first of these that applies; for large
  motion, :func:`simulate` takes LSODA (stiff joints are common) and :func:`integrate` "dopri"
  with the LSODA hand-off (the faster one on records with measured inputs);
* a ``scipy.integrate.solve_ivp`` method name (``"RK45"``, ``"Radau"``, ``"BDF"``, ...).

Every integration restarts at the edges of the model's own input laws (pulse edges, sweep ends),
so an adaptive step never jumps over a short pulse. What depends on the parameters only -- the
equilibrium, M0, C, K, B, the joint laws' remainder, the matrix exponentials of a grid step --
is computed once per parameter vector (:func:`linear_workspace`). Times in s, states
x = (q, u) in SI units."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .blas import single_blas_thread
from .errors import InputError, did_you_mean
from .inputs import SampledInputs
from .integrators import (
    dopri_on_grid,
    exact_linear_response,
    exponential_on_grid,
    lsoda_on_grid,
    lsoda_piece,
)
from .runtime import CompiledModel


@dataclass
class SimulationResult:
    """Time history: t (s), q and u (len(t) x n), coordinate names."""
    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    coordinates: list
    model: str = ""
    info: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)      # coordinate -> m or rad (from simulate)

    def __getitem__(self, name):
        if name in self.coordinates:
            return self.q[:, self.coordinates.index(name)]
        if name.endswith("_rate") and name[:-5] in self.coordinates:
            return self.u[:, self.coordinates.index(name[:-5])]
        raise KeyError(f"no coordinate '{name}'{did_you_mean(name, self.coordinates)}")

    def to_csv(self, path):
        header = ",".join(["t"] + self.coordinates + [f"{c}_rate" for c in self.coordinates])
        np.savetxt(path, np.column_stack([self.t, self.q, self.u]), delimiter=",",
                   header=header, comments="", fmt="%.10g")

    def plot(self, path=None, coordinates=None, title=None):
        """Coordinates against time; saves a PNG when ``path`` is given."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        names = coordinates or self.coordinates[: min(len(self.coordinates), 8)]
        units = {nme: self.units.get(nme.removesuffix("_rate"), "m or rad")
                 + ("/s" if nme.endswith("_rate") and nme not in self.coordinates else "")
                 for nme in names}
        fig, ax = plt.subplots(figsize=(9, 4.5))
        for nme in names:
            ax.plot(self.t, self[nme], label=f"{nme} ({units[nme]})")
        ax.set_xlabel("time (s)")
        shown = sorted(set(units.values()))
        ax.set_ylabel(f"{'coordinate' if len(names) > 1 else names[0]} ({', '.join(shown)})")
        ax.set_title(title or f"{self.model}: simulated coordinates")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        fig.tight_layout()
        if path:
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return fig


# beyond this an integration takes minutes (LSODA through solve_ivp: about 100 us a step,
# 31 steps a cycle measured on a 16 kHz joint mode): say so instead of hanging
MAX_STEPS = 1_000_000


METHODS = ("auto", "exact", "exponential", "dopri", "lsoda")
SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
DEFAULT_SAMPLES = 1001   # output times of a span given without t_eval


def simulate(model: CompiledModel, t, x0=None, inputs=None, params=None, method="auto", *,
             t_eval=None, rtol=1e-8, atol=1e-10, linear=None, max_step=np.inf,
             max_steps=MAX_STEPS) -> SimulationResult:
    """Integrate a compiled model.

    t: a span (t0, t1) in s, with the output times in ``t_eval`` (default: 1001 uniform times),
    or the output times themselves (increasing; the integration starts at the first).
    x0: a state array (q, u), a dict {coordinate: q, coordinate_rate: u} (the others at the
    static equilibrium, rates zero), or None for rest at the equilibrium. inputs: see
    :meth:`CompiledModel.input_vector`, or :class:`~kanegen.inputs.SampledInputs`. params: dict
    of parameter overrides. method: see the module docstring. ``linear=True`` (default: when
    the model lacks the ``large_motion`` effect) integrates M0 x'' + C x' + K x = B w(t) + g
    about the equilibrium, g the nonlinear part of the joint laws. ``max_steps``: an
    integration whose fastest lightly damped mode needs more steps than this is refused up
    front with the numbers (:func:`check_integrable`); None runs it anyway. ``max_step`` (s)
    bounds the step of the LSODA and SciPy methods.
    """
    t_span, t_out = _output_times(t, t_eval)
    if method not in METHODS + SCIPY_METHODS:
        raise InputError(f"unknown method {method!r}{did_you_mean(str(method), METHODS)}; "
                         f"expected one of {', '.join(METHODS + SCIPY_METHODS)}")
    pv = model.param_vector(params)
    x = initial_state(model, x0, pv)
    if linear is None:
        linear = "large_motion" not in model.effects
    with single_blas_thread():
        if max_steps:
            jac0 = (linear_workspace(model, pv).A if linear else    # an estimate will do
                    model.jacobian(t_span[0], x, p=pv, inputs=inputs, exact=False))
            check_integrable(model, jac0, t_span, max_steps=max_steps, atol=atol)
        # "auto" for large motion is LSODA: the explicit C integrator is the fits' choice on
        # records with measured inputs (integrate), but 2.8x slower on the stiff 78-DOF human
        if method in SCIPY_METHODS or np.isfinite(max_step) or (method == "auto" and not linear):
            return _with_units(model, _solve_ivp(model, t_span, x, pv, t_out, inputs,
                                                 "LSODA" if method in METHODS else method,
                                                 rtol, atol, linear, max_step))
        # the grid engine starts on its first time: integrate from t0 when the outputs do not
        starts = t_out[0] == t_span[0]
        grid = t_out if starts else np.concatenate([[t_span[0]], t_out])
        res = integrate(model, grid, x, pv, inputs, linear, rtol, atol, method)
    if not starts:
        res.t, res.q, res.u = res.t[1:], res.q[1:], res.u[1:]
    return _with_units(model, res)


def _with_units(model, res: SimulationResult) -> SimulationResult:
    res.units = {c: model.coordinate_unit(c) for c in res.coordinates}
    return res


def _output_times(t, t_eval):
    """(span, output times) from simulate's ``t`` and ``t_eval``, checked."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)):
        raise InputError(f"t must be a span (t0, t1) or increasing output times, got {t!r}")
    if len(t) == 2 and t_eval is None:
        t_out = np.linspace(t[0], t[1], DEFAULT_SAMPLES)
    elif len(t) == 2:
        t_out = np.asarray(t_eval, dtype=float).ravel()
    else:
        if t_eval is not None:
            raise InputError("give the output times either as t or as t_eval, not both")
        t_out = t
    span = (float(t[0]), float(t[-1]))
    if not span[1] > span[0]:
        raise InputError(f"the time span must increase, got {span[0]:g} .. {span[1]:g} s")
    if len(t_out) == 0 or np.any(np.diff(t_out) < 0) or t_out[0] < span[0] \
            or t_out[-1] > span[1] * (1 + 1e-12) + 1e-12:
        raise InputError("output times must increase and lie within the span "
                         f"{span[0]:g} .. {span[1]:g} s")
    return span, t_out


def initial_state(model, x0, pv) -> np.ndarray:
    """The state (q, u) from simulate's ``x0``: None (rest at the equilibrium), a dict of
    coordinates (and ``<coordinate>_rate`` speeds) or an array of 2n values."""
    n = model.n
    if x0 is None:
        return np.concatenate([model.equilibrium(pv), np.zeros(n)])
    if not isinstance(x0, dict):
        return model.checked(x0, 2 * n, "x0")
    # the equilibrium only fills coordinates x0 does not give (a model in free fall has none,
    # and needs none when every coordinate is given)
    known = known_state(model, x0)
    given = all(c in x0 for c in model.coordinates)
    x = np.concatenate([model.rest_position(pv) if given else model.equilibrium(pv),
                        np.zeros(n)])
    for j, v in known.items():
        x[j] = v
    return x


def known_state(model, x0) -> dict:
    """{state index: value} of initial values given as {coordinate: q (m or rad),
    <coordinate>_rate: u}, checked: an unknown name, or a value that is not a finite number,
    is an error that names it."""
    out = {}
    for name, v in (x0 or {}).items():
        if name in model.coordinates:
            j = model.coordinates.index(name)
        elif name.endswith("_rate") and name[:-5] in model.coordinates:
            j = model.n + model.coordinates.index(name[:-5])
        else:
            names = list(model.coordinates) + [c + "_rate" for c in model.coordinates]
            raise InputError(f"x0: '{name}' is not a coordinate or a coordinate rate of model "
                             f"'{model.name}'{did_you_mean(name, names)}")
        try:
            value = float(v)
        except (TypeError, ValueError):
            raise InputError(f"x0: {name} = {v!r} is not a number") from None
        if not np.isfinite(value):
            raise InputError(f"x0: {name} = {v!r} is not a finite number")
        out[j] = value
    return out


@dataclass
class LinearWorkspace:
    """What a small-motion simulation needs that depends on the parameters only: the linear
    model about the equilibrium, the state matrices A (2n x 2n) and B (n rows of the
    accelerations), the equilibrium state, the joint laws' nonlinear remainder (None without
    such laws, see :mod:`kanegen.joint_laws`) and M0^-1; ``exponentials`` keeps the matrix
    exponentials per grid step."""
    lin: object
    A: np.ndarray
    B: np.ndarray
    x_eq: np.ndarray
    law: object
    mass_inverse: np.ndarray
    exponentials: dict = field(default_factory=dict)

    def exponential(self, key, compute):
        if key not in self.exponentials:
            self.exponentials[key] = compute()
        return self.exponentials[key]


def linear_workspace(model, pv) -> LinearWorkspace:
    """The :class:`LinearWorkspace` of the parameter vector ``pv`` (computed once, kept in the
    model's per-parameter cache)."""
    def compute():
        lin = model.linearize(p=pv)
        A, B_state = lin.state_matrices()
        n = model.n
        # small-motion kinematics, but the nonlinear joint laws in full (kanegen.joint_laws)
        return LinearWorkspace(lin, A, B_state[n:], np.concatenate([lin.q0, np.zeros(n)]),
                               model.joint_law_remainder(pv, lin.q0), lin.mass_inverse)
    return model.per_parameters("linear_workspace", pv, compute)


def law_pieces(model, pv, t0, t1, t=None) -> list:
    """[t0, edges..., t1]: the times between which the model's own input laws are smooth, so
    an integration restarts at each edge; with output times ``t``, an edge a rounding error off
    a sample is that sample."""
    edges = [float(b) for b in model.breakpoints(pv) if t0 < b < t1]
    if edges and t is not None and len(t) > 1:
        near = np.clip(np.searchsorted(t, edges), 1, len(t) - 1)
        near = np.where(np.abs(t[near - 1] - edges) < np.abs(t[near] - edges), near - 1, near)
        tol = 1e-9 * (np.abs(edges) + float(np.min(np.diff(t))))
        edges = sorted(set(np.where(np.abs(t[near] - edges) < tol, t[near], edges)))
        edges = [float(b) for b in edges if t0 < b < t1]
    return [t0, *edges, t1]


def check_integrable(model, jac, t_span, steps_per_cycle=31, max_steps=MAX_STEPS, atol=1e-10):
    """Refuse, with the numbers, an integration that would take millions of steps: a mode
    so fast and so lightly damped that any integrator accurate to rtol must follow each of
    its cycles over the span (a light arm on a very stiff joint spring). A fast mode that
    decays quickly is no obstacle: the stiff methods (LSODA, BDF, Radau) step over it."""
    lam = np.linalg.eigvals(np.asarray(jac, dtype=float))
    lam = lam[np.isfinite(lam)]
    if not lam.size:
        return
    span = float(t_span[1] - t_span[0])
    steps = 0.0
    worst = None
    for z in lam:
        if abs(z.imag) < 1e-12:
            continue
        decay = -z.real
        # followed until it has decayed from O(0.1) to the absolute tolerance
        alive = span if decay <= 0 else min(span, np.log(0.1 / atol) / decay)
        cycles = abs(z.imag) / (2 * np.pi) * alive
        if cycles * steps_per_cycle > steps:
            steps, worst = cycles * steps_per_cycle, z
    if steps > max_steps:
        f = abs(worst.imag) / (2 * np.pi)
        zeta = -worst.real / abs(worst)
        slow = [abs(z) for z in lam if 1e-9 < abs(z) < 0.5 * abs(worst)]
        ratio = f", {abs(worst) / min(slow):.3g} times the slowest" if slow else ""
        raise InputError(
            f"model '{model.name}': its fastest mode ({f:.4g} Hz, damping ratio {zeta:.2g}"
            f"{ratio}) would need about {steps:.2g} integration steps over {span:g} s; "
            "shorten the span, add joint damping to that mode, or "
            "stiffen/lighten the model less (simulate(..., max_steps=None) runs it anyway)")


def _solve_ivp(model, t_span, x, pv, t_eval, inputs, method, rtol, atol, linear, max_step):
    """simulate with a SciPy method (LSODA through odeint), restarted at the law edges."""
    from scipy.integrate import solve_ivp
    n = model.n
    pieces = law_pieces(model, pv, *t_span) if inputs is None else list(t_span)
    stiff = method in ("Radau", "BDF", "LSODA")
    if linear:
        ws = linear_workspace(model, pv)
        A_q, A_u, Bm, law = ws.A[n:, :n], ws.A[n:, n:], ws.B, ws.law
        q0 = ws.lin.q0

        def fun(t, y):
            w = model.input_vector(t, pv, inputs)[:len(model.inputs)]
            du = A_q @ (y[:n] - q0) + A_u @ y[n:] + Bm @ w
            if law is not None:
                du += ws.mass_inverse @ law(y[:n], y[n:])
            return np.concatenate([y[n:], du])
        kw = {"jac": lambda t, y: ws.A} if stiff else {}   # LSODA wants a callable
    else:
        fun = model.rhs_function(pv, inputs)
        kw = {"jac": model.jacobian_function(pv, inputs)} if stiff else {}
    ts, ys, nfev = [], [], 0
    for k, (a, b) in enumerate(zip(pieces[:-1], pieces[1:], strict=False)):
        last = k == len(pieces) - 2
        te = t_eval[(t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))]
        if not last:  # also integrate to b to carry the state across the edge
            te = np.append(te, b)
        if method == "LSODA":
            tt, yy, n_f = lsoda_piece(fun, kw["jac"], a, b, x, te, rtol, atol, max_step)
        else:
            sol = solve_ivp(fun, (a, b), x, method=method, t_eval=te, rtol=rtol, atol=atol,
                            max_step=max_step, **kw)
            if not sol.success:
                raise InputError(f"integration failed at t = {sol.t[-1]:g} s: {sol.message}")
            tt, yy, n_f = sol.t, sol.y, sol.nfev
        nfev += n_f
        x = yy[:, -1].copy()
        if not last:
            tt, yy = tt[:-1], yy[:, :-1]
        ts.append(tt)
        ys.append(yy)
    t_out, y_out = np.concatenate(ts), np.concatenate(ys, axis=1)
    return SimulationResult(t_out, y_out[:n].T, y_out[n:].T, list(model.coordinates), model.name,
                            {"nfev": nfev, "method": method, "linear": bool(linear),
                             "restarts": len(pieces) - 2})


def integrate(model, t, x0, pv, inputs=None, linear=None, rtol=1e-8, atol=1e-10,
              method="auto", lsoda=True) -> SimulationResult:
    """The response at the samples ``t`` (s) from the state ``x0`` (2n array) with the
    parameter vector ``pv``: :func:`simulate`'s engine, without its argument handling, for fits
    that simulate thousands of times. ``inputs``: None (the model's time laws), a dict as
    :meth:`CompiledModel.input_vector` takes, or :class:`~kanegen.inputs.SampledInputs`
    (measured inputs, linear between their samples). method: "auto", "exact",
    "exponential", "dopri" or "lsoda" (module docstring); "auto" takes the exact or
    exponential solution of a small-motion model when the grid is uniform and every input is
    sampled on it, else "dopri" for the nonlinear kernels (LSODA where it meets a stiff
    system, or for inputs given as callables). ``lsoda=False``: a system the fast methods
    cannot solve is a ValueError instead of an LSODA run (a fit's trial at an extreme
    parameter value, which LSODA took 30 s to simulate on 30,000 samples, is not worth it)."""
    t = np.asarray(t, dtype=float)
    x = np.array(x0, dtype=float)
    if linear is None:
        linear = "large_motion" not in model.effects
    if method not in METHODS:
        raise InputError(f"integrate: method must be one of {', '.join(METHODS)}, got "
                         f"{method!r}")
    on_grid = inputs.on_grid(model, t) if isinstance(inputs, SampledInputs) else None
    sampled = on_grid is not None
    w, flags = on_grid if sampled else (None, None)
    all_sampled = sampled and (flags is None or inputs.laws_vanish(model, pv, flags))
    if model.inputs and inputs is not None and not sampled and method == "dopri":
        raise InputError("integrate: method 'dopri' takes inputs as samples on t "
                         "(SampledInputs) or the model's own laws")
    ws = linear_workspace(model, pv) if linear else None
    if method in ("auto", "exact", "exponential") and linear:
        res = _linear_on_grid(model, t, x, pv, ws, w if all_sampled else None)
        if res is not None or method == "auto":
            if res is not None:
                return res
            if not lsoda and ws.law is not None:
                raise ValueError(f"model '{model.name}': the joint laws are too stiff for the "
                                 "exponential integrator (LSODA not asked for)")
        else:
            raise InputError(f"integrate: method {method!r} needs a uniform grid with every "
                             "input sampled on it (or none); use 'lsoda'")
    elif method in ("exact", "exponential"):
        raise InputError(f"integrate: method {method!r} solves the small-oscillation model; "
                         "this model has large_motion (use linear=True, or 'dopri')")
    # restart where an input law the model still computes has a jump or a kink (measured
    # inputs on t replace every law)
    pieces = [t[0], t[-1]] if all_sampled else law_pieces(model, pv, t[0], t[-1], t)
    use_c = (not linear and method in ("auto", "dopri") and (sampled or inputs is None or
                                                            not model.inputs))
    return _integrate_pieces(model, t, x, pv, inputs, ws, pieces, use_c, method,
                             w, None if all_sampled else flags, rtol, atol, lsoda)


def _linear_on_grid(model, t, x, pv, ws, w):
    """The small-motion model's exact (or, with joint laws, exponential) solution on a uniform
    grid; None when the grid or the inputs do not allow it."""
    n = model.n
    if ws.law is None:
        y = exact_linear_response(model, t, x, ws, w)
    else:
        y = exponential_on_grid(model, t, x, pv, ws, w)
    if y is None:
        return None
    return SimulationResult(t, y[:, :n], y[:, n:], list(model.coordinates), model.name,
                            {"linear": True, "restarts": 0,
                             "method": "exact" if ws.law is None else "exponential",
                             "joint_laws": ws.law is not None})


def _integrate_pieces(model, t, x, pv, inputs, ws, pieces, use_c, method, w, flags, rtol,
                      atol, lsoda=True):
    """dopri (or LSODA) from piece to piece of ``pieces``, the state carried across edges."""
    n = model.n
    bound2 = (1e8 * (1.0 + float(np.max(np.abs(x))))) ** 2   # a diverging trial stops early
    out = np.empty((len(t), 2 * n))
    info = {"linear": ws is not None, "restarts": len(pieces) - 2, "rhs_evaluations": 0}
    with single_blas_thread():
        for k, (a, b) in enumerate(zip(pieces[:-1], pieces[1:], strict=False)):
            last = k == len(pieces) - 2
            sel = np.where((t >= a) & ((t <= b) if last else (t < b)))[0]
            starts_on_sample = len(sel) > 0 and t[sel[0]] == a
            inner = t[sel[1:]] if starts_on_sample else t[sel]
            grid = np.concatenate([[a], inner, [] if last else [b]])
            y = None
            if use_c:
                wg = None if w is None else np.column_stack(
                    [np.interp(grid, t, col) for col in w.T])   # samples at the piece's grid
                y = dopri_on_grid(model, grid, x, pv, wg, flags, rtol, atol, bound2, info)
                if y is None and method == "dopri":
                    raise InputError(f"integration of model '{model.name}' is too stiff for "
                                     "the explicit method near t = "
                                     f"{info['t_stiff']:g} s; use method='lsoda'")
            if y is None and use_c and not lsoda:
                raise ValueError(f"model '{model.name}' is too stiff for the explicit method "
                                 f"near t = {info.get('t_stiff', a):g} s (LSODA not asked for)")
            if y is None:
                y = lsoda_on_grid(model, grid, x, pv, inputs, ws, rtol, atol, bound2)
                info["method"] = "lsoda"
            else:
                info["method"] = "dopri"
            keep = y[(0 if starts_on_sample else 1):(len(grid) if last else len(grid) - 1)]
            out[sel] = keep
            x = y[-1].copy()
    return SimulationResult(t, out[:, :n], out[:, n:], list(model.coordinates), model.name,
                            info)
