"""Updating model parameters to test data (seed 000, procedure step 5: "validate and adjust the
stiffness and damping coefficients of the finite-segment model by using the modal analysis
results").

:func:`update_parameters` fits chosen parameters of a compiled model to measured natural
frequencies (Hz) and/or a measured frequency response (receptance, output per input) by
``scipy.optimize.least_squares`` on the logarithms of the parameters, so every parameter
stays positive and parameters of very different sizes (N m^2 and s) are fitted on one scale.
Each evaluation linearises the compiled model at the trial values (exact complex-step
matrices, no recompilation).

Residuals: natural frequencies as relative errors (f_model - f_meas) / f_meas; an FRF as the
complex log ratio log(H_model / H_meas), i.e. a log-magnitude error (nepers) and a phase error
(rad) per frequency line, so a resonance peak and an antiresonance weigh alike.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, did_you_mean


@dataclass
class UpdateResult:
    """Outcome of :func:`update_parameters`.

    parameters: fitted values (name -> value, the model's units); initial: starting values;
    relative_std: approximate one-standard-deviation relative uncertainty of each fitted value
    from the Jacobian at the solution and the residual scatter; p: the full parameter vector;
    frequencies_hz: the model's matched natural frequencies at the solution (if fitted to
    frequencies); residuals, cost (half the sum of squared residuals), success, message, nfev.
    """
    parameters: dict
    initial: dict
    relative_std: dict
    p: np.ndarray
    frequencies_hz: np.ndarray | None
    residuals: np.ndarray
    cost: float
    success: bool
    message: str
    nfev: int
    details: dict = field(default_factory=dict)


def elastic_frequencies(lin, count=None, rigid_rel_tol=1e-6):
    """Undamped natural frequencies (Hz, ascending) without the rigid-body (~0 Hz) modes,
    the first ``count`` of them."""
    f, _ = lin.undamped_modes()
    f = f[f >= rigid_rel_tol * max(f.max(), 1e-300)]
    return f if count is None else f[:count]


def _fitted_parameters(model, parameters, p) -> tuple:
    """The fitted parameter names, their positions in the model's parameter vector, the full
    starting vector and the fitted parameters' starting values (the model's units, all > 0)."""
    names = list(model.parameters)
    if not parameters:
        raise InputError(f"name the parameters to fit; the model has {', '.join(names)}")
    parameters = [parameters] if isinstance(parameters, str) else list(parameters)
    for k in parameters:
        if k not in model.parameters:
            raise InputError(f"model '{model.name}' has no parameter '{k}'"
                             f"{did_you_mean(k, names)}")
    idx = [names.index(k) for k in parameters]
    p_start = model.param_vector(p)
    theta0 = p_start[idx].copy()
    if np.any(theta0 <= 0):
        bad = [k for k, v in zip(parameters, theta0, strict=False) if v <= 0]
        raise InputError(f"parameters are fitted on a log scale and must start positive: "
                         f"{', '.join(bad)}")
    return parameters, idx, p_start, theta0


def _measured_frf(model, frf) -> tuple:
    """The measured receptance checked: frequencies (Hz), H (complex, output per input), the
    input channel's index and the output as given."""
    f_frf, H_meas, inp, out = frf
    f_frf = np.asarray(f_frf, dtype=float).ravel()
    H_meas = np.asarray(H_meas, dtype=complex).ravel()
    if f_frf.shape != H_meas.shape:
        raise InputError(f"frf: {f_frf.size} frequencies but {H_meas.size} values of H")
    if isinstance(inp, str):
        if inp not in model.inputs:
            raise InputError(f"frf input '{inp}' is not an input of model '{model.name}'"
                             f"{did_you_mean(inp, model.inputs)}; inputs: "
                             f"{', '.join(model.inputs) or 'none'}")
        inp = model.inputs.index(inp)
    return f_frf, H_meas, inp, out


def _output_row(model, out, pv, lin) -> np.ndarray:
    """The FRF output as a row c over the linear model's coordinates (output = c . x)."""
    if callable(out):
        c = np.asarray(out(pv), dtype=float)
    elif isinstance(out, str):
        if out not in model.coordinates:
            raise InputError(f"frf output '{out}' is not a coordinate"
                             f"{did_you_mean(out, model.coordinates)}")
        c = np.eye(model.n)[model.coordinates.index(out)]
    elif np.isscalar(out):
        c = np.eye(model.n)[int(out)]
    else:
        c = np.asarray(out, dtype=float)
    T = getattr(lin, "T", None)      # a constrained model: q - q0 = T y
    if T is not None and c.shape == (T.shape[0],):
        c = c @ T
    return c


def _matched_frequencies(lin, count, select_modes, mode_indices) -> np.ndarray:
    """The model's natural frequencies (Hz) matched to the first ``count`` measured ones."""
    if select_modes is not None:
        f = np.asarray(select_modes(lin), dtype=float)
    elif mode_indices is not None:
        f = lin.undamped_modes()[0][np.asarray(mode_indices)]
    else:
        f = elastic_frequencies(lin)
    if f.size < count:
        raise InputError(f"the model has {f.size} matching modes, fewer than the "
                         f"{count} measured frequencies")
    return f[:count]


def _log_bounds(parameters, theta0, bounds) -> tuple:
    """Bounds (low, high) of the unknowns x = log(theta / theta0) from bounds in the
    parameters' units (a missing side unbounded)."""
    lo, hi = np.full(len(parameters), -np.inf), np.full(len(parameters), np.inf)
    for j, k in enumerate(parameters):
        b = (bounds or {}).get(k)
        if b is not None:
            if b[0] is not None:
                lo[j] = np.log(b[0] / theta0[j])
            if b[1] is not None:
                hi[j] = np.log(b[1] / theta0[j])
    return lo, hi


def _relative_std(sol, parameters) -> dict:
    """Approximate relative one-standard-deviation uncertainty of each fitted parameter from
    the Jacobian at the solution and the residual scatter (NaN without redundancy)."""
    m, k = sol.fun.size, len(parameters)
    rel_std = {name: float("nan") for name in parameters}
    if m > k:
        J = sol.jac
        s2 = 2.0 * sol.cost / (m - k)
        try:
            cov = s2 * np.linalg.inv(J.T @ J)
            rel_std = {name: float(np.sqrt(max(cov[j, j], 0.0)))
                       for j, name in enumerate(parameters)}
        except np.linalg.LinAlgError:
            pass
    return rel_std


def update_parameters(model, targets=None, parameters=None, *, frequencies_hz=None, frf=None,
                      p=None, bounds=None, q0=None, linearize=None, select_modes=None,
                      mode_indices=None, frequency_weight=1.0, frf_weight=1.0,
                      max_nfev=200, xtol=1e-10, ftol=1e-12) -> UpdateResult:
    """Fit ``parameters`` of a compiled model to test data.

    model: a :class:`~kanegen.runtime.CompiledModel`.
    targets / frequencies_hz: measured natural frequencies (Hz), matched in ascending order to
      the model's elastic modes (rigid-body modes skipped), or to ``mode_indices`` (indices
      into the model's ascending undamped frequencies), or to what ``select_modes(lin)``
      returns (Hz array; e.g. only the in-plane bending modes of a beam).
    frf: (freqs_hz, H, input, output): a measured receptance H (complex, output per input,
      e.g. m/N) at freqs_hz; input: the model's input channel (name or index); output: a
      coordinate (name or index), a row vector c over the coordinates (output = c . x) or a
      callable(p_vector) returning that row (a body point's displacement, for instance).
    parameters: names of the parameters to fit (all must be positive).
    p: starting values (dict of overrides or a full vector; default the model's defaults);
      the other parameters stay at these values.
    bounds: name -> (low, high) in the parameter's units (either may be None).
    q0: linearisation point (default: the static equilibrium); linearize: a callable
      (model, p_vector) -> LinearModel replacing ``model.linearize`` (e.g.
      ``kanegen.models.beams.beam_linearize`` for a supported beam tip).
    frequency_weight, frf_weight: multiply the two groups of residuals.
    """
    if frequencies_hz is None and targets is not None:
        frequencies_hz = targets
    if frequencies_hz is None and frf is None:
        raise InputError("give measured natural frequencies (targets / frequencies_hz) or an "
                         "frf = (freqs_hz, H, input, output) to update to")
    parameters, idx, p_start, theta0 = _fitted_parameters(model, parameters, p)

    if linearize is None:
        def linearize(mdl, pv):
            return mdl.linearize(q0=q0, p=pv)

    f_meas = None if frequencies_hz is None else np.asarray(frequencies_hz, dtype=float).ravel()
    if frf is not None:
        f_frf, H_meas, inp, out = _measured_frf(model, frf)

    def pvec(x):
        pv = p_start.copy()
        pv[idx] = theta0 * np.exp(x)
        return pv

    def residual(x):
        pv = pvec(x)
        lin = linearize(model, pv)
        parts = []
        if f_meas is not None:
            f_model = _matched_frequencies(lin, f_meas.size, select_modes, mode_indices)
            parts.append(frequency_weight * (f_model / f_meas - 1.0))
        if frf is not None:
            H = lin.receptance(f_frf, inp) @ _output_row(model, out, pv, lin)
            r = np.log(H / H_meas)
            parts.append(frf_weight * np.concatenate([r.real, r.imag]))
        return np.concatenate(parts)

    lo, hi = _log_bounds(parameters, theta0, bounds)
    x0 = np.clip(np.zeros(len(idx)), lo + 1e-12, hi - 1e-12)
    from scipy.optimize import least_squares
    sol = least_squares(residual, x0, bounds=(lo, hi), method="trf", x_scale=1.0,
                        max_nfev=max_nfev, xtol=xtol, ftol=ftol)
    pv = pvec(sol.x)
    rel_std = _relative_std(sol, parameters)
    f_fit = (_matched_frequencies(linearize(model, pv), f_meas.size, select_modes, mode_indices)
             if f_meas is not None else None)
    return UpdateResult(parameters={n: float(v) for n, v in zip(parameters, pv[idx], strict=False)},
                        initial={n: float(v) for n, v in zip(parameters, theta0, strict=False)},
                        relative_std=rel_std, p=pv, frequencies_hz=f_fit, residuals=sol.fun,
                        cost=float(sol.cost), success=bool(sol.success), message=sol.message,
                        nfev=int(sol.nfev))
