"""Sensor candidates: faults of the measurement, not of the model. Each acts on the channels the
model simulates, never on its equations:

  sensor_delay   sensor.delay      one delay of every channel behind the inputs (s), any sign;
                 sensor.delay.<group> one a group of channels when the record mixes groups
                 (coordinates -- encoders and their rates --, accelerometers, other body
                 points: each its own acquisition chain)
  sensor_gain    gain.<channel>    a calibration error of one channel (dimensionless)
  sensor_offset  offset.<channel>  a constant offset of one channel (the channel's unit)
  sensor_misalignment  tilt.<channel>.<axis>  an accelerometer's sensing axis tilted towards
                 each of the two other ground axes (rad, small: the share of that component
                 it reads)

so that a channel reads ``(1 + gain) y(t - delay) + offset``, y the true response -- for an
accelerometer y = a . (e + tilt_1 e_1 + tilt_2 e_2) -- (for transfer functions ``(1 + gain)
H(f) exp(-2 pi i f delay)``; an offset and a tilt do not apply there). A
parameter name holds a dot, which no model parameter can (model parameters are identifiers):
the names never collide with the model's, and :func:`split` tells them apart. A delay needs a
forced record: in a free response it is a shift of the initial state.
"""
from __future__ import annotations

import numpy as np

SENSOR = ("sensor_delay", "sensor_gain", "sensor_offset", "sensor_misalignment")
DELAY = "sensor.delay"
PER_CHANNEL = {"sensor_gain": "gain.", "sensor_offset": "offset.",
               "sensor_misalignment": "tilt."}
TILT = PER_CHANNEL["sensor_misalignment"]
PREFIXES = ("sensor.",) + tuple(PER_CHANNEL.values())


def is_sensor_parameter(name) -> bool:
    """Whether ``name`` is a sensor candidate's parameter (not the model's)."""
    return name.startswith(PREFIXES)


def split(params) -> tuple:
    """(model parameters, sensor parameters) of a parameter dictionary."""
    model, sensor = {}, {}
    for k, v in params.items():
        (sensor if k.startswith(PREFIXES) else model)[k] = v
    return model, sensor


def model_parameters(params) -> dict:
    """The model's own parameters of a dictionary that may hold sensor parameters."""
    return split(params)[0]


def channel_groups(channels, outputs) -> dict:
    """channel -> its group: "coordinates" (a coordinate or its rate), "accelerometers" (an
    acceleration [[output]]) or "points" (another [[output]]); a transfer function by its
    output (the part before '/')."""
    out = {}
    for c in channels:
        name = c.split("/", 1)[0]
        o = (outputs or {}).get(name)
        out[c] = "coordinates" if o is None else (
            "accelerometers" if o.get("quantity") == "acceleration" else "points")
    return out


def delay_of(sensor, channel, groups) -> float:
    """A channel's fitted delay (s): its group's, else the one of every channel."""
    g = (groups or {}).get(channel)
    return float(sensor.get(f"{DELAY}.{g}", sensor.get(DELAY, 0.0)))


def sensor_parameters(effect, channels, outputs=None) -> dict:
    """{new parameter: 0} of a sensor candidate for the measured ``channels``; a misalignment
    at the accelerometers among them (``outputs``: the model's [[output]] tables by name),
    toward each of the two ground axes its own is not."""
    if effect == "sensor_delay":
        groups = sorted(set(channel_groups(channels, outputs).values()))
        return {DELAY: 0.0} if len(groups) < 2 else {f"{DELAY}.{g}": 0.0 for g in groups}
    if effect == "sensor_misalignment":
        return {f"{TILT}{c}.{a}": 0.0 for c in accelerometers(channels, outputs)
                for a in "xyz" if a != outputs[c]["axis"]}
    return {PER_CHANNEL[effect] + c: 0.0 for c in channels}


def accelerometers(channels, outputs) -> list:
    """The channels that are body-point accelerations along a ground axis."""
    return [c for c in channels if c in (outputs or {}) and
            outputs[c].get("quantity") == "acceleration"]


def tilted(sensor) -> bool:
    """Whether the sensor parameters hold a misalignment (the simulation must then keep the
    three components of each accelerometer's point)."""
    return any(k.startswith(TILT) for k in sensor)


def unit(name, channel_units) -> str:
    """A sensor parameter's unit: s, 1, or its channel's (``channel_units``: name -> unit)."""
    if name.startswith(DELAY):
        return "s"
    if name.startswith(PER_CHANNEL["sensor_gain"]):
        return "1"
    if name.startswith(TILT):
        return "rad"
    return channel_units.get(name[len(PER_CHANNEL["sensor_offset"]):], "")


def fractional_delay(y, shift):
    """Samples of y(t - shift dt) on the uniform grid of ``y`` (``shift`` in samples, any
    real): four-point cubic Lagrange interpolation, the ends held at the first and last
    sample. Interpolation error about 6e-4 of the amplitude at 16 samples a period (the coarse
    record's least), below a 0.5 % noise level; a linear one would leave 2 %."""
    n = len(y)
    m = int(np.floor(shift))
    mu = 1.0 - (shift - m)          # position between samples k-m-1 (0) and k-m (1)
    w = (-mu * (mu - 1) * (mu - 2) / 6, (mu + 1) * (mu - 1) * (mu - 2) / 2,
         -(mu + 1) * mu * (mu - 2) / 2, (mu + 1) * mu * (mu - 1) / 6)
    k = np.arange(n)
    out = np.zeros(n, dtype=np.result_type(y, float))
    for j, wj in zip((-2, -1, 0, 1), w, strict=True):
        out += wj * y[np.clip(k - m + j, 0, n - 1)]
    return out


def distort(sim, sensor, data, vectors=None, groups=None):
    """The simulated channels ``sim`` (name -> samples) as faulty sensors would read them, for
    the sensor parameters ``sensor`` (see the module); ``data``: the record (its grid);
    ``vectors``: each accelerometer's three ground components (a misalignment reads them);
    ``groups``: channel -> group (:func:`channel_groups`, for delays by group)."""
    if not sensor:
        return sim
    if vectors and tilted(sensor):
        sim = dict(sim)
        for k, e in sensor.items():
            if k.startswith(TILT) and e:
                c, axis = k[len(TILT):].rsplit(".", 1)
                sim[c] = sim[c] + e * vectors[c][:, "xyz".index(axis)]
    gains, offsets = PER_CHANNEL["sensor_gain"], PER_CHANNEL["sensor_offset"]
    out = {}
    frequency = data.kind == "frequency"
    dt = float(data.x[1] - data.x[0]) if len(data.x) > 1 else 1.0
    for c, y in sim.items():
        y = np.asarray(y)
        delay = delay_of(sensor, c, groups)
        if delay:
            y = y * np.exp(-2j * np.pi * data.x * delay) if frequency else \
                fractional_delay(y, delay / dt)
        g = sensor.get(gains + c, 0.0)
        if g:
            y = (1.0 + g) * y
        o = sensor.get(offsets + c, 0.0)
        if o:
            y = y + o
        out[c] = y
    return out


def corrected(data, sensor, groups=None):
    """The record with a fitted sensor fault taken out: each channel (y - offset) / (1 +
    gain), read ``delay`` later (samples whose corrected time falls outside the record are
    dropped, inputs kept on the samples that remain). A misalignment stays in: taking it out
    needs the other axes' accelerations, which the record does not hold. Returns a
    Measurement."""
    gains, offsets = PER_CHANNEL["sensor_gain"], PER_CHANNEL["sensor_offset"]
    t = np.asarray(data.x, dtype=float)
    keep = np.ones(len(t), bool)
    channels = {}
    for c, y in data.channels.items():
        y = (np.asarray(y) - sensor.get(offsets + c, 0.0)) / (1.0 + sensor.get(gains + c, 0.0))
        delay = delay_of(sensor, c, groups)
        if delay:
            if data.kind == "frequency":
                y = y * np.exp(2j * np.pi * t * delay)
            else:
                y = fractional_delay(y, -delay / float(t[1] - t[0]))
        channels[c] = y
        if delay and data.kind == "time":
            keep &= (t + delay >= t[0]) & (t + delay <= t[-1])
    return type(data)(data.kind, t[keep], {c: v[keep] for c, v in channels.items()},
                      {k: np.asarray(v)[keep] for k, v in data.inputs.items()}, data.source)


def probe_scale(name, data, content_frequency) -> float:
    """Typical size of a sensor parameter: a delay of a tenth of a radian at the top of the
    record's content (``content_frequency``, Hz; at least a sample), a 5 % gain, an offset
    of 5 % of its channel's rms."""
    if name.startswith(DELAY):
        if data.kind == "frequency":
            return 0.1 / (2 * np.pi * max(float(np.max(data.x)), 1e-9))
        dt = float(data.x[1] - data.x[0])
        return max(0.1 / (2 * np.pi * max(content_frequency, 1e-9)), dt)
    if name.startswith(PER_CHANNEL["sensor_gain"]):
        return 0.05
    if name.startswith(TILT):
        return 0.05      # rad, about 3 degrees
    d = data.channels[name[len(PER_CHANNEL["sensor_offset"]):]]
    return 0.05 * max(float(np.sqrt(np.mean(np.abs(d) ** 2))), 1e-12)


# laws that leave the equations the same at every instant (in a frame turning at a constant
# rate too): a delay of a response to them is a shift of its initial state
STEADY_LAWS = ("constant", "constant_rate")


def _forced(data, desc) -> bool:
    """Whether a time record is driven by something that changes with time: a measured input,
    or the model's own loads, ground motion or prescribed motions with a time law."""
    laws = [load.law for load in desc.loads] + \
        ([desc.ground_motion.law] if desc.ground_motion is not None else []) + \
        [d.prescribed for b in desc.bodies for d in b.dofs if d.prescribed is not None]
    return bool(data.inputs) or any(law.kind not in STEADY_LAWS for law in laws)


def applicable_sensors(cands, data, desc, requested, notes, outputs=None) -> tuple:
    """(candidates, {sensor effect: {new parameter: 0}}): the sensor candidates of ``cands``
    that the record can show -- no offset of a transfer function, no delay of a free response
    (there it is a shift of the initial state) -- the others as they are; a ``requested`` one
    that does not apply gets a sentence in ``notes``."""
    keep, new = [], {}
    for c in cands:
        if c not in SENSOR:
            keep.append(c)
            continue
        why = None
        if c == "sensor_offset" and data.kind == "frequency":
            why = "a transfer function has no offset"
        elif c == "sensor_delay" and data.kind == "time" and not _forced(data, desc):
            why = ("a free response (no input, load or prescribed motion): a delay there is a "
                   "shift of the initial state")
        elif c == "sensor_misalignment" and data.kind == "frequency":
            why = "the transfer functions of the other axes are not measured"
        elif c == "sensor_misalignment" and not accelerometers(data.channels, outputs):
            why = "no channel is an accelerometer ([[output]] with quantity = \"acceleration\")"
        if why:
            if requested:
                notes.append(f"{c}: not applicable ({why})")
            continue
        keep.append(c)
        new[c] = sensor_parameters(c, data.channels, outputs)
    return keep, new
