"""The model's channels on a record: the simulated counterparts of a measurement's columns
(coordinates, their rates ``<coordinate>_rate``, ``[[output]]`` body points) driven by its
measured inputs, the initial state fitted to the record, model FRFs for frequency-domain data,
stacked residuals for fits, and synthetic measurements (a model's response with noise) for tests
and examples."""
from __future__ import annotations

import numpy as np

from ..errors import InputError, did_you_mean
from ..inputs import SampledInputs
from ..simulation import initial_state, integrate, known_state
from .files import (
    RATE_SUFFIX,
    Measurement,
    channel_names,
    frf_channel,
    rate_of,
    write_measurement,
)

QUANTITY_UNITS = {"displacement": "m", "velocity": "m/s", "acceleration": "m/s^2"}


def channel_unit(model, name, frf=False) -> str:
    """The unit of a record's channel: a coordinate's (m or rad), its rate's (m/s or rad/s),
    an ``[[output]]``'s by its quantity (m, m/s, m/s^2); with ``frf``, a channel ``OUTPUT/INPUT``
    (or ``OUTPUT`` of a one-input model): the output's unit per the input's (m/s^2 for
    ground_acceleration, N or N m for a load); "" for a name that is none of these."""
    from ..model.description import rate_unit
    out, _, inp = name.partition("/")
    if out.endswith((".velocity", ".acceleration")) and out.split(".")[0] in model.coordinates:
        coord, quantity = out.split(".")
        unit = rate_unit(model.coordinate_unit(coord), 1 if quantity == "velocity" else 2)
    elif out in model.coordinates:
        unit = model.coordinate_unit(out)
    elif rate_of(model, out):
        unit = rate_unit(model.coordinate_unit(rate_of(model, out)), 1)
    elif out in model.outputs:
        unit = QUANTITY_UNITS.get(model.outputs[out]["quantity"], "")
    else:
        return ""
    if not frf:
        return unit
    inp = inp or (model.inputs[0] if len(model.inputs) == 1 else "")
    return f"{unit} per {'m/s^2' if inp == 'ground_acceleration' else 'N or N m'}"


def output_spec(model, name) -> str:
    """An analysis-style output spec for a channel (coordinate, its rate or model-file
    output)."""
    if name in model.coordinates:
        return name
    if rate_of(model, name):
        return f"{rate_of(model, name)}.velocity"
    o = model.outputs[name]
    pt = ",".join(repr(float(v)) for v in o["point"])
    return f"{o['body']}@{pt}.{o['quantity']}.{o['axis']}"


# ----------------------------------------------------------------------------------------
# model responses at the data's samples
# ----------------------------------------------------------------------------------------
def simulate_channels(model, data: Measurement, params=None, linear=None, fit_initial=True,
                      x0=None, rtol=1e-8, map_=map):
    """Simulate the model over the data's time grid with its measured inputs and initial state;
    returns ({channel: model samples}, simulation result).

    The initial state of the measured coordinates is estimated from the data: first from a
    quadratic through the first samples, then (``fit_initial``) refined by up to three Gauss-Newton
    step on the whole record -- a finite difference of noisy samples would start the model
    with a wrong rate, whose lightly damped transient then pollutes the whole comparison.
    ``x0``: known initial values {coordinate: q, <coordinate>_rate: u} (m or rad, and per s),
    used as given and not refined; the other coordinates start at rest at the equilibrium.
    ``rtol``: the integration tolerance where the integrator is adaptive; ``map_``: how the
    Gauss-Newton columns are evaluated (a thread pool's map runs them at once: the simulations
    release the GIL).
    """
    t = data.x
    inputs = measured_inputs(data)
    pv = model.param_vector(params)
    known = known_state(model, x0)
    x0 = np.concatenate([model.equilibrium(pv), np.zeros(model.n)])
    k = 7   # a local fit: over a longer window a quadratic no longer follows an oscillation
    measured = []
    for i, coord, rate in measured_coordinates(model, data):
        if coord is not None:
            c2, c1, c0 = np.polyfit(t[:k] - t[0], data.channels[coord][:k], 2)
            x0[i], x0[model.n + i] = c0, c1
        if rate is not None:     # the measured rate itself, not a difference of positions
            x0[model.n + i] = np.polyfit(t[:k] - t[0], data.channels[rate][:k], 2)[2]
        measured += [j for j in (i, model.n + i) if j not in known]
    for j, v in known.items():
        x0[j] = v
    out, res = channels_from(model, data, pv, inputs, linear, x0, rtol)
    span = max(t[-1] - t[0], 1e-9)
    for _ in range(3 if fit_initial and measured and len(measured) <= 12 else 0):
        r0 = stacked_residuals(out, data)
        scale = np.array([_state_scale(model, data, j, span) for j in measured])

        def column(jh, x0=x0, r0=r0):
            j, h = jh
            xp = x0.copy()
            xp[j] += h
            r = stacked_residuals(channels_from(model, data, pv, inputs, linear, xp, rtol)[0],
                                  data)
            return (r - r0) / h
        J = np.column_stack(list(map_(column, zip(measured, 1e-3 * scale, strict=True))))
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r0))):
            break
        step, *_ = np.linalg.lstsq(J, -r0, rcond=None)
        x1 = x0.copy()
        x1[measured] += step
        out1, res1 = channels_from(model, data, pv, inputs, linear, x1, rtol)
        gain = np.sum(r0 ** 2) - np.sum(stacked_residuals(out1, data) ** 2)
        if gain <= 0:
            break
        out, res, x0 = out1, res1, x1
        if gain < 1e-6 * np.sum(r0 ** 2):
            break
    return out, res


def measured_coordinates(model, data) -> list:
    """(index, coordinate channel, rate channel) of each coordinate a time record measures by
    its position or by its rate (``<coordinate>_rate``); the channel a record lacks is None.
    Their positions and rates make the initial state fitted to the record."""
    found = {}
    for name in data.channels:
        if name in model.coordinates:
            found.setdefault(name, [None, None])[0] = name
        elif rate_of(model, name):
            found.setdefault(rate_of(model, name), [None, None])[1] = name
    return [(model.coordinates.index(c), *pair) for c, pair in found.items()]


def _state_scale(model, data, j, span):
    """The size of state j's initial-state step: the measured coordinate's spread (for a rate,
    times 10 cycles over the record); with only its rate measured, the rate's spread (for a
    position, over the same frequency)."""
    i = j % model.n
    coord = model.coordinates[i]
    per_second = 2 * np.pi / span * 10
    if coord in data.channels:
        return max(np.std(data.channels[coord]), 1e-9) * (1.0 if j < model.n else per_second)
    rate = max(np.std(data.channels[coord + RATE_SUFFIX]), 1e-9)
    return rate / per_second if j < model.n else rate


def stacked_residuals(sim, data):
    """Residuals of all channels, each scaled by its data rms, as one vector."""
    parts = []
    for name, d in data.channels.items():
        s = np.sqrt(np.mean(np.abs(d) ** 2)) or 1.0
        parts.append((sim[name] - d) / s)
    return np.concatenate(parts)


def measured_inputs(data):
    """The measurement's input columns as :class:`SampledInputs` (None without any)."""
    return SampledInputs(data.x, data.inputs) if data.inputs else None


def linear_forcing(model, lin, t, Q, U, pv, inputs=None) -> np.ndarray:
    """The small-motion model's generalized force along a trajectory (samples x n; N or N m):
    -K (q - q0) - C u + B w + the joint laws' remainder in full, as the model is integrated --
    its M0 q'' (``lin``: the linearisation at ``pv``)."""
    F = -(Q - lin.q0) @ lin.K.T - U @ lin.C.T
    if model.inputs:
        F += model.input_samples(t, pv, inputs)[:, :len(model.inputs)] @ lin.B.T
    law = model.joint_law_remainder(pv, lin.q0)
    if law is not None:
        F += law.along(Q, U)
    return F


def channels_from(model, data, pv, inputs, linear, x0, rtol=1e-8, vectors=None, lsoda=True):
    """The model's samples of every data channel, simulated from x0 (to the relative tolerance
    ``rtol`` where the integrator is adaptive); body-point outputs along the whole trajectory
    in one C loop. ``vectors``: a dictionary that receives, for each body-point channel, its
    quantity's three ground components (samples x 3: what a misaligned sensor reads from);
    ``lsoda=False``: a system too stiff for the fast integrators is a ValueError."""
    t = data.x
    res = integrate(model, t, x0, pv, inputs, linear, rtol=rtol, lsoda=lsoda)
    out = {}
    need_acc = any(n in model.outputs and model.outputs[n]["quantity"] == "acceleration"
                   for n in data.channels)
    qdd = None
    if need_acc and res.info["linear"]:
        # the linear trajectory's own acceleration (the nonlinear rhs at its states is not
        # the derivative of its rates)
        lin = model.linearize(p=pv)
        qdd = np.linalg.solve(lin.M, linear_forcing(model, lin, t, res.q, res.u, pv,
                                                    inputs).T).T
    elif need_acc:
        qdd = model.accelerations(t, res.q, res.u, pv, inputs)
    points = []
    for name in data.channels:
        if name in model.coordinates or rate_of(model, name):
            out[name] = res[rate_of(model, name) + RATE_SUFFIX if rate_of(model, name) else name]
        else:
            points.append(name)
    outs = [model.outputs[name] for name in points]
    samples = model.points_along([(o["body"], o["point"]) for o in outs], t, res.q, res.u, qdd,
                                 pv, inputs) if points else []
    for name, o, s in zip(points, outs, samples, strict=True):
        v = s[o["quantity"] if o["quantity"] != "displacement" else "position"]
        out[name] = v[:, "xyz".index(o["axis"])]
        if vectors is not None:
            vectors[name] = v
    return out, res


def synthetic_measurement(model, t, channels, inputs=None, x0=None, params=None, noise=0.0,
                          seed=0, linear=None, path=None, frf=False) -> Measurement:
    """A measurement made with a model: its ``channels`` (coordinates or ``[[output]]`` names)
    simulated on the uniform grid ``t`` (s) from ``x0`` (a state array, a dict of coordinates
    and ``<coordinate>_rate`` speeds with the others at the equilibrium, or None: rest there),
    driven by ``inputs`` (name -> samples on t, kept as measured input columns), plus white
    noise of ``noise`` times each channel's standard deviation (fixed ``seed``). Written as a
    time-domain CSV when ``path`` is given. For testing a model-vs-measurement workflow on data
    whose truth is known.

    ``frf=True`` makes a frequency-domain record instead, as :func:`read_measurement` returns
    one: ``t`` is then the frequencies f (Hz, >= 0, increasing), each channel a transfer
    function named ``OUTPUT/INPUT`` (or ``OUTPUT`` for a one-input model; OUTPUT a coordinate,
    its rate or an ``[[output]]``, INPUT a model input), its samples the complex response of
    the model linearised at its equilibrium for ``params`` (output unit per input unit: m/N,
    rad/(N m), (m/s^2)/(m/s^2), ...), plus complex white noise of ``noise`` times the
    channel's rms magnitude (real and imaginary parts each of variance 1/2 of that, fixed
    ``seed``). ``path`` writes the CSV ``f,<channel>.re,<channel>.im,...``; ``inputs``,
    ``x0`` and ``linear`` do not apply."""
    if frf:
        return _synthetic_frf(model, t, channels, inputs, x0, params, noise, seed, linear, path)
    t = np.asarray(t, dtype=float)
    known = channel_names(model)
    for c in channels:
        if c not in known:
            raise InputError(f"synthetic_measurement: model '{model.name}' has no channel "
                             f"'{c}'{did_you_mean(c, known)}")
    pv = model.param_vector(params)
    x = initial_state(model, x0, pv)
    inputs = {k: np.asarray(v, dtype=float) for k, v in (inputs or {}).items()}
    blank = Measurement("time", t, {c: t for c in channels}, inputs, "synthetic")
    clean, _ = channels_from(model, blank, pv, measured_inputs(blank), linear, x)
    rng = np.random.default_rng(seed)
    noisy = {c: clean[c] + noise * np.std(clean[c]) * rng.normal(size=len(t)) for c in channels}
    data = Measurement("time", t, noisy, inputs, str(path) if path else "synthetic")
    if path is not None:
        write_measurement(data, path)
    return data


def _synthetic_frf(model, f, channels, inputs, x0, params, noise, seed, linear, path):
    """The frequency-domain record of :func:`synthetic_measurement` (``frf=True``)."""
    src = "synthetic_measurement"
    if inputs or x0 is not None or linear is not None:
        raise InputError(f"{src}: an FRF record (frf=True) takes no inputs, x0 or linear: "
                         "it is the linearised model's response")
    f = np.asarray(f, dtype=float)
    if f.ndim != 1 or np.any(f < 0) or np.any(np.diff(f) <= 0):
        raise InputError(f"{src}: FRF frequencies must be >= 0 Hz and increase strictly")
    blank = Measurement("frequency", f, {c: f for c in channels}, {}, src)
    clean = model_frfs(model, blank, params)   # checks the OUTPUT/INPUT names
    rng = np.random.default_rng(seed)
    noisy = {}
    for c in channels:
        H = clean[c]
        scale = noise * np.sqrt(np.mean(np.abs(H) ** 2)) / np.sqrt(2)
        re = rng.normal(size=len(f))
        noisy[c] = H + scale * (re + 1j * rng.normal(size=len(f)))
    data = Measurement("frequency", f, noisy, {}, str(path) if path else "synthetic")
    if path is not None:
        write_measurement(data, path)
    return data


def model_frfs(model, data: Measurement, params=None):
    """The model's transfer function of each FRF channel of ``data`` at its frequencies (the
    model linearised for ``params``): {channel: complex samples}."""
    from ..analysis.response import frf
    lin = model.linearize(p=params)
    out = {}
    for name in data.channels:
        o, i = frf_channel(model, name, data.source)
        out[name] = frf(model, data.x, i, output_spec(model, o), lin=lin, p=params).response
    return out
