"""Simulation: the model's time response from the compiled kernels.

:func:`simulate` integrates the nonlinear kernels (or the small-oscillation model) over a time
span with SciPy; :func:`integrate` gives the response at the samples of a record, choosing the
fastest exact method (the linear model's matrix exponential, the generated C Dormand-Prince
integrator, LSODA with the exact Jacobian). Times in s, states x = (q, u) in SI units."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError, did_you_mean
from .inputs import SampledInputs
from .runtime import CompiledModel, single_blas_thread


@dataclass
class SimulationResult:
    """Time history: t (s), q and u (len(t) x n), coordinate names."""
    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    coordinates: list
    model: str = ""
    info: dict = field(default_factory=dict)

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
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for nme in names:
            ax.plot(self.t, self[nme], label=nme)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("coordinate (m or rad)")
        ax.set_title(title or f"{self.model}: simulated coordinates")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        fig.tight_layout()
        if path:
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return fig


# beyond this an integration takes minutes (LSODA through solve_ivp: about 100 us a step,
# 31 steps a cycle measured on a 16 kHz joint mode): say so instead of hanging
MAX_STEPS = 1_000_000


def simulate(model: CompiledModel, t_span, x0=None, params=None, t_eval=None, inputs=None,
             method="LSODA", rtol=1e-8, atol=1e-10, linear=None, max_step=np.inf,
             max_steps=MAX_STEPS):
    """Integrate a compiled model with ``scipy.integrate.solve_ivp``.

    t_span (s); x0 = (q, u) array, or a dict {coordinate: q} (rates zero), or None for rest at
    the static equilibrium; params: dict of overrides; inputs: see
    :meth:`CompiledModel.input_vector`. ``linear=True`` (default: when the model lacks the
    ``large_motion`` effect) integrates M0 x'' + C x' + K x = B w(t) + g about the
    equilibrium, g the nonlinear part of the joint laws (friction, cubic springs: small-motion
    kinematics, the laws in full).
    ``max_steps``: an integration whose fastest lightly damped mode needs more steps than this
    is refused up front with the numbers (:func:`check_integrable`); None runs it anyway.
    The default LSODA switches between non-stiff and stiff steps (stiff joint springs make
    explicit methods crawl); stiff methods (Radau, BDF, LSODA) get the exact Jacobian.
    """
    with single_blas_thread():
        return _simulate(model, t_span, x0, params, t_eval, inputs, method, rtol, atol, linear,
                         max_step, max_steps)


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


def _lsoda_piece(fun, jac, a, b, x, t_eval, rtol, atol, max_step, samples=1001):
    """LSODA from a to b through ``scipy.integrate.odeint`` (solve_ivp's LSODA keeps memory
    from every call: 0.14 MB per 156-state integration in SciPy 1.17, measured; odeint's
    stays flat). Output at ``t_eval`` or, without it, on ``samples`` uniform times."""
    from scipy.integrate import odeint
    te = np.linspace(a, b, samples) if t_eval is None else np.asarray(t_eval, dtype=float)
    # a first output a rounding error after a (a breakpoint beside a sample) is a itself:
    # LSODA refuses an output time that close to its start
    starts_at_a = te.size and 0 <= te[0] - a <= 1e-9 * max(1.0, abs(b))
    times = te if starts_at_a else np.concatenate([[a], te])
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # odeint's warning repeats the message raised below
        y, info = odeint(fun, x, times, Dfun=jac, tfirst=True, rtol=rtol, atol=atol,
                         hmax=0.0 if not np.isfinite(max_step) else max_step,
                         full_output=True, mxstep=50_000)
    if info["message"] != "Integration successful.":
        # odeint leaves the diagnostics of unreached outputs uninitialised: name the piece
        raise InputError(f"integration failed between t = {a:g} and {b:g} s: "
                         f"{info['message']}")
    if times is not te:
        y = y[1:]
    return te, y.T, int(info["nfe"][-1]) if len(info["nfe"]) else 0


def _simulate(model, t_span, x0, params, t_eval, inputs, method, rtol, atol, linear, max_step,
              max_steps):
    from scipy.integrate import solve_ivp
    pv = model.param_vector(params)
    n = model.n
    if x0 is None:
        x = np.concatenate([model.equilibrium(pv), np.zeros(n)])
    elif isinstance(x0, dict):
        # the equilibrium only fills coordinates x0 does not give (a model in free fall has
        # none, and needs none when every coordinate is given)
        given = all(c in x0 for c in model.coordinates)
        x = np.concatenate([model.rest_position(pv) if given else model.equilibrium(pv),
                            np.zeros(n)])
        for k, v in x0.items():
            if k in model.coordinates:
                x[model.coordinates.index(k)] = v
            elif k.endswith("_rate") and k[:-5] in model.coordinates:
                x[n + model.coordinates.index(k[:-5])] = v
            else:
                raise InputError(f"unknown coordinate '{k}'{did_you_mean(k, model.coordinates)} "
                                 "in x0")
    else:
        x = model._vec(x0, 2 * n, "x0")
    if linear is None:
        linear = "large_motion" not in model.effects
    # restart the integrator at every discontinuity of the model's input laws: an adaptive
    # step started at rest would otherwise step over a short pulse entirely
    edges = []
    if inputs is None:
        edges = [b for b in model.kernels.breakpoints(pv) if t_span[0] < b < t_span[1]]
    pieces = [t_span[0], *edges, t_span[1]]
    stiff = method in ("Radau", "BDF", "LSODA")
    if linear:
        lin = model.linearize(p=pv)
        Minv = lin.mass_inverse
        jac_lin, B_state = lin.state_matrices()
        A_q, A_u, Bm = jac_lin[n:, :n], jac_lin[n:, n:], B_state[n:]
        # small-motion kinematics; joint laws (friction, cubic springs) kept in full
        law = model.joint_law_remainder(pv, lin.q0)

        def fun(t, y):
            w = model.input_vector(t, pv, inputs)[:len(model.inputs)]
            dq = y[:n] - lin.q0
            du = A_q @ dq + A_u @ y[n:] + Bm @ w
            if law is not None:
                du += Minv @ law(y[:n], y[n:])
            return np.concatenate([y[n:], du])
        kw = {"jac": lambda t, y: jac_lin} if stiff else {}   # LSODA wants a callable
    else:
        fun = model.rhs_function(pv, inputs)
        kw = {"jac": model.jacobian_function(pv, inputs)} if stiff else {}
    if max_steps:
        jac0 = jac_lin if linear else model.jacobian(t_span[0], x, p=pv, inputs=inputs)
        check_integrable(model, jac0, t_span, max_steps=max_steps, atol=atol)
    ts, ys, nfev = [], [], 0
    t_eval = None if t_eval is None else np.asarray(t_eval, dtype=float)
    for k, (a, b) in enumerate(zip(pieces[:-1], pieces[1:], strict=False)):
        last = k == len(pieces) - 2
        te = None
        if t_eval is not None:
            te = t_eval[(t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))]
            if not last:  # also integrate to b to carry the state across the edge
                te = np.append(te, b)
        if method == "LSODA":
            tt, yy, n_f = _lsoda_piece(fun, kw["jac"], a, b, x, te, rtol, atol, max_step)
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


class _Diverged(InputError):
    """A simulation whose state ran away (raised from inside the integrator's callback)."""


def integrate(model, t, x0, pv, inputs=None, linear=None, rtol=1e-8, atol=1e-10,
              method="auto"):
    """The model's response at the samples ``t`` (s) from state ``x0``: the same equations as
    :func:`kanegen.simulation.simulate` -- the nonlinear kernels, or the linearised
    M0 x'' + C x' + K x = B w about the equilibrium.

    ``inputs``: None (the model's time laws), a dict as :meth:`CompiledModel.input_vector`
    takes, or :class:`SampledInputs` (measured inputs, linear between their samples).

    method "auto" picks, in order:
      * the linear model on a uniform grid, with no inputs or with every input sampled on ``t``:
        its exact solution (matrix exponential; a first-order hold is exact for a linearly
        interpolated input);
      * "dopri": the generated C integrator (Dormand-Prince 5(4), every step ending on the next
        sample, so the kinks of a sampled input cost nothing): one Python call per simulation;
      * "lsoda": LSODA through ``scipy.integrate.odeint`` with the kernels' exact Jacobian, for
        inputs given as Python callables, and as the fallback when the explicit method meets a
        stiff system (more than 20000 steps in one sample interval).
    The integration restarts at the edges of the model's own input laws (pulses, sweeps)."""
    from .simulation import SimulationResult
    t = np.asarray(t, dtype=float)
    n = model.n
    x = np.array(x0, dtype=float)
    if linear is None:
        linear = "large_motion" not in model.effects
    if method not in ("auto", "dopri", "lsoda"):
        raise InputError(f"integrate: method must be 'auto', 'dopri' or 'lsoda', got {method!r}")
    bound2 = (1e8 * (1.0 + float(np.max(np.abs(x))))) ** 2   # a diverging trial stops early
    on_grid = inputs.on_grid(model, t) if isinstance(inputs, SampledInputs) else None
    sampled = on_grid is not None
    w, flags = on_grid if sampled else (None, None)
    all_sampled = sampled and (flags is None or inputs.laws_vanish(model, pv, flags))
    if model.inputs and inputs is not None and not sampled and method == "dopri":
        raise InputError("integrate: method 'dopri' takes inputs as samples on t "
                         "(SampledInputs) or the model's own laws")
    lin_system = None
    if linear:
        lin = model.linearize(p=pv)
        Minv = lin.mass_inverse
        A, B_state = lin.state_matrices()
        Bm = B_state[n:]
        q0 = np.concatenate([lin.q0, np.zeros(n)])
        # small-motion kinematics, but joint laws (friction, cubic springs) in full
        law = model.joint_law_remainder(pv, lin.q0)
        lin_system = (A, Bm, q0, law, Minv)
        if method == "auto":
            ww = w if all_sampled else None
            exact = (_exact_linear(model, t, x, pv, inputs, A, Bm, q0, ww) if law is None else
                     _exponential_laws(model, t, x, pv, A, Bm, q0, ww, law, Minv))
            if exact is not None:
                return SimulationResult(t, exact[:, :n], exact[:, n:], list(model.coordinates),
                                        model.name, {"linear": True, "restarts": 0,
                                                     "method": "exact" if law is None else
                                                     "exponential", "joint_laws": law is not None})
    # restart where an input law the model still computes has a jump or a kink (measured
    # inputs on t replace every law)
    edges = [] if all_sampled else [b for b in model.kernels.breakpoints(pv)
                                    if t[0] < b < t[-1]]
    if edges and len(t) > 1:   # an edge a rounding error off a sample is that sample
        near = np.clip(np.searchsorted(t, edges), 1, len(t) - 1)
        near = np.where(np.abs(t[near - 1] - edges) < np.abs(t[near] - edges), near - 1, near)
        tol = 1e-9 * (np.abs(edges) + float(np.min(np.diff(t))))
        edges = sorted(set(np.where(np.abs(t[near] - edges) < tol, t[near], edges)))
        edges = [float(b) for b in edges if t[0] < b < t[-1]]
    pieces = [t[0], *edges, t[-1]]
    use_c = (not linear and method in ("auto", "dopri") and (sampled or inputs is None or
                                                            not model.inputs))
    out = np.empty((len(t), 2 * n))
    info = {"linear": bool(linear), "restarts": len(pieces) - 2, "rhs_evaluations": 0}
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
                y = _dopri(model, grid, x, pv, wg, None if all_sampled else flags, rtol, atol,
                           bound2, info)
                if y is None and method == "dopri":
                    raise InputError(f"integration of model '{model.name}' is too stiff for "
                                     "the explicit method near t = "
                                     f"{info['t_stiff']:g} s; use method='lsoda'")
            if y is None:
                y = _lsoda(model, grid, x, pv, inputs, lin_system, rtol, atol, bound2)
                info["method"] = "lsoda"
            else:
                info["method"] = "dopri"
            keep = y[(0 if starts_on_sample else 1):(len(grid) if last else len(grid) - 1)]
            out[sel] = keep
            x = y[-1].copy()
    return SimulationResult(t, out[:, :n], out[:, n:], list(model.coordinates), model.name,
                            info)


DOPRI_MAX_STEPS = 3000    # explicit steps in one sample interval before the system counts as stiff
DOPRI_CHUNK = 32    # samples handed to the C integrator a call
# rhs evaluations a sample (7 a step) beyond which a trial counts as stiff: the implicit method
# (LSODA) is then the faster one (the double pendulum of tests/test_diagnose.py: 17 a sample
# on average over the fits of one diagnosis)
STIFF_EVALUATIONS_PER_SAMPLE = 2000


def _dopri(model, grid, x, pv, w, flags, rtol, atol, bound2, info):
    """States on ``grid`` by the generated C integrator; None when it meets a stiff system.

    The grid goes to C a chunk of samples at a time, so that a stiff trial (a fit trying a
    huge damper: 73 million evaluations, 32 s for one 800-sample record of a double pendulum)
    is recognised within one chunk, by its evaluations a sample, and handed to the implicit
    method instead of being stepped through explicitly."""
    y = np.empty((len(grid), 2 * model.n))
    y[0] = x
    start = 0
    while start < len(grid) - 1:
        end = min(start + DOPRI_CHUNK, len(grid) - 1)
        wc = None if w is None else np.ascontiguousarray(w[start:end + 1])
        part = np.empty((end - start + 1, 2 * model.n))
        status, t_reached, evals = model.kernels.integrate(
            np.ascontiguousarray(grid[start:end + 1]), np.ascontiguousarray(y[start]), pv, wc,
            flags, rtol, atol, 0.0, DOPRI_MAX_STEPS, bound2, part)
        info["rhs_evaluations"] += int(evals)
        if status == 3:
            raise _Diverged(f"integration of model '{model.name}' diverged near t = "
                            f"{t_reached:g} s")
        if status != 0 or evals > STIFF_EVALUATIONS_PER_SAMPLE * (end - start):
            info["t_stiff"] = t_reached if status != 0 else float(grid[start])
            return None
        y[start + 1:end + 1] = part[1:]
        start = end
    return y


def _lsoda(model, grid, x, pv, inputs, lin_system, rtol, atol, bound2):
    """States on ``grid`` by LSODA (scipy.integrate.odeint keeps the output grid inside
    Fortran: about 7x faster than solve_ivp's LSODA), with the exact Jacobian."""
    from scipy.integrate import odeint
    n = model.n
    if lin_system is not None:
        A, Bm, q0, law, Minv = lin_system
        n_in = len(model.inputs)

        def fun(tk, y):
            if not y.dot(y) < bound2:   # NaN too
                raise _Diverged(f"integration of model '{model.name}' diverged near t = "
                                f"{tk:g} s")
            dy = A @ (y - q0)
            if n_in:
                dy[n:] += Bm @ model.input_vector(tk, pv, inputs)[:n_in]
            if law is not None:   # the joint laws' nonlinear remainder
                dy[n:] += Minv @ law(y[:n], y[n:])
            return dy

        def jac(tk, y):
            return A
    else:
        f = model.rhs_function(pv, inputs)
        kern = model.kernels
        zero_in = model.input_vector(0.0, pv)
        J = np.empty((2 * n, 2 * n))

        def fun(tk, y):
            if not y.dot(y) < bound2:   # NaN too
                raise _Diverged(f"integration of model '{model.name}' diverged near t = "
                                f"{tk:g} s")
            return f(tk, y)

        def jac(tk, y):
            w = zero_in if not model.inputs else model.input_vector(tk, pv, inputs)
            kern.rhs_jacobian(float(tk), np.ascontiguousarray(y, dtype=float), pv, w, J)
            return J
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        y, info = odeint(fun, x, grid, Dfun=jac, rtol=rtol, atol=atol, tfirst=True,
                         full_output=True, mxstep=20000)
    if info["message"] != "Integration successful." or not np.all(np.isfinite(y)):
        rows = np.where(~np.all(np.isfinite(y), axis=1))[0]
        bad = grid[rows[0]] if len(rows) else grid[-1]
        raise InputError(f"integration of model '{model.name}' failed near t = "
                         f"{bad:g} s ({info['message'].strip()})")
    return y


def _grid_step(t, n_inputs, w):
    """The step of a uniform grid on which a solution of first-order-hold inputs is exact:
    None when t is not uniform (or too short), or the model has inputs not given as samples."""
    if len(t) < 2:
        return None
    dt = float(t[1] - t[0])
    if dt <= 0 or np.max(np.abs(np.diff(t) - dt)) > 1e-9 * dt:
        return None
    if n_inputs and w is None:
        return None
    return dt


def _exponential_laws(model, t, x, pv, A, Bm, q0, w, law, Minv, substeps=2, tol=1e-10):
    """x(t_k) of the small-oscillation model with nonlinear joint laws, x' = A (x - q0) + B w
    + [0; M0^-1 g(q, u)], g the laws' remainder (see CompiledModel.joint_law_remainder), on a
    uniform grid: an exponential integrator in C (kg_integrate_laws) -- the linear part exact
    (stiff joints cost nothing), inputs and g held first-order over each of ``substeps`` steps
    per sample interval, the end value of g by fixed-point iteration (a small correction).
    None when the grid or the inputs do not allow it, or the fixed point fails (then LSODA
    integrates the same system)."""
    from scipy.linalg import expm
    n2 = A.shape[0]
    n = n2 // 2
    m = len(model.inputs)
    dt = _grid_step(t, m, w)
    if dt is None:
        return None
    h = dt / substeps
    active = np.ascontiguousarray(law.active, dtype=np.intc)
    na = len(active)
    B = np.zeros((n2, m + na))
    B[n:, :m] = Bm
    B[n:, m:] = Minv[:, active]
    mv = m + na
    Maug = np.zeros((n2 + 2 * mv, n2 + 2 * mv))
    Maug[:n2, :n2], Maug[:n2, n2:n2 + mv] = A, B
    Maug[n2:n2 + mv, n2 + mv:] = np.eye(mv)
    E = expm(Maug * h)
    Phi, G0, G1 = E[:n2, :n2], E[:n2, n2:n2 + mv], E[:n2, n2 + mv:] / h

    def block(M, cols):   # at least one column: the C side takes a pointer to [0, 0]
        out = np.zeros((n2, max(cols.stop - cols.start, 1)))
        out[:, :cols.stop - cols.start] = M[:, cols]
        return np.ascontiguousarray(out)
    n_alloc = max(m, 1)
    wv = np.zeros((len(t), n_alloc)) if w is None else np.ascontiguousarray(w[:, :n_alloc])
    y0 = np.ascontiguousarray(np.asarray(x, dtype=float) - q0)
    out = np.empty((len(t), n2))
    status = model.kernels.integrate_laws(
        substeps, y0, pv, wv, m, np.ascontiguousarray(Phi), block(G0, slice(0, m)),
        block(G1, slice(0, m)), active, block(G0, slice(m, mv)), block(G1, slice(m, mv)),
        np.ascontiguousarray(law.q0, dtype=float), np.ascontiguousarray(law.F0),
        np.ascontiguousarray(law.kd), np.ascontiguousarray(law.cd), tol, 50,
        1e16 * (1.0 + float(y0 @ y0)), out)
    if status == 3:
        raise _Diverged(f"the model '{model.name}' diverges")
    if status != 0:
        return None
    return out + q0


def _exact_linear(model, t, x, pv, inputs, A, Bm, q0, w):
    """x(t_k) of x' = A (x - q0) + B w on a uniform grid, exactly: x_{k+1} - q0 = Phi (x_k - q0)
    + G0 w_k + G1 (w_{k+1} - w_k) / dt from one matrix exponential of the system augmented
    with a linearly varying input; None when the grid or the inputs do not allow it (inputs
    from laws or callables: ``w`` the sampled inputs on t, or None)."""
    from scipy.linalg import expm
    n2 = A.shape[0]
    m = len(model.inputs)
    dt = _grid_step(t, m, w)
    if dt is None:
        return None
    out = np.empty((len(t), n2))
    y = np.asarray(x, dtype=float) - q0
    if not m:
        Phi = expm(A * dt)
        for k in range(len(t)):
            out[k] = y
            y = Phi @ y
    else:
        B = np.vstack([np.zeros((n2 // 2, m)), Bm])
        M = np.zeros((n2 + 2 * m, n2 + 2 * m))
        M[:n2, :n2], M[:n2, n2:n2 + m] = A, B
        M[n2:n2 + m, n2 + m:] = np.eye(m)
        E = expm(M * dt)
        Phi, G0, G1 = E[:n2, :n2], E[:n2, n2:n2 + m], E[:n2, n2 + m:]
        w = w[:, :m]
        dw = np.diff(w, axis=0) / dt
        for k in range(len(t)):
            out[k] = y
            if k < len(t) - 1:
                y = Phi @ y + G0 @ w[k] + G1 @ dw[k]
    if not np.all(np.isfinite(out)):
        raise _Diverged(f"the linear model '{model.name}' diverges")
    return out + q0
