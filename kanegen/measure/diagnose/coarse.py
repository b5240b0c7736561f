"""The record a diagnosis scans and fits on first: the band its channels and inputs occupy,
where a free response has decayed into the noise, and the measurement cut to that part and
thinned to that band (the fits then end on the whole record at full rate, see
:class:`.fit.Fitter`). Times in s, frequencies in Hz."""
from __future__ import annotations

import numpy as np

# A record sampled this much faster than its content is fitted on every D-th sample first
# (see coarse_record); the fits then end on the whole record at full rate
SAMPLES_PER_CYCLE = 16
MAX_DECIMATION = 8
COARSE_MIN_SAMPLES = 4000    # shorter records are fitted as they are, and no coarse record
                             # is shorter
# A free response is scanned and fitted on its first part holding this share of every
# channel's energy above the noise (see response_window), when that part is under
# WINDOW_MAX of the record
WINDOW_SHARE = 0.95
WINDOW_MAX = 0.8


def cosine_power(v):
    """(P, floor) of a record: the power of its cosine transform (DCT-II, orthonormal: the
    record extended evenly, so its two ends meet; Parseval holds, so P sums to the energy about
    the mean) and the median line of the spectrum's upper half, where a record sampled well
    above its content holds noise alone."""
    from scipy.fft import dct
    v = np.real(np.asarray(v, dtype=float))
    P = dct(v - np.mean(v), type=2, norm="ortho") ** 2
    return P, float(np.median(P[len(P) // 2:]))


def content_frequency(data, share=0.999) -> float:
    """The frequency (Hz) below which ``share`` of the energy of every channel and measured
    input lies, above the noise floor (the median power of the upper half of the spectrum,
    taken off each line): the band a coarse record must keep. The spectrum is the cosine
    transform's (the record extended evenly, so its two ends meet): an FFT's periodic
    extension jumps from the last sample to the first, and that step's 1/f tail put the band
    of a free decay whose modes all lie below 10 Hz at 197 Hz (4 kHz, 250,000 samples)."""
    dt = float(data.x[1] - data.x[0])
    top = 0.0
    for v in list(data.channels.values()) + list(data.inputs.values()):
        P, floor = cosine_power(v)
        P = np.clip(P - floor, 0.0, None)
        total = P.sum()
        if total > 0:
            k = min(np.searchsorted(np.cumsum(P), share * total), len(P) - 1)
            top = max(top, float(k / (2 * len(P) * dt)))   # line k of a DCT-II, Hz
    return top


def response_window(data) -> int:
    """The number of samples from the start that hold WINDOW_SHARE of every channel's energy
    about its rest value (the mean of the record's last quarter) above the noise (per sample,
    the cosine spectrum's median line over its upper half, as a chi-square median): where a
    free response has decayed into the noise, the record tells little more."""
    n = len(data.x)
    end = 1
    for v in data.channels.values():
        v = np.real(np.asarray(v, dtype=float))
        noise = cosine_power(v)[1] / 0.4549     # a line's noise power: chi-square(1)'s median
        e = np.cumsum((v - np.mean(v[-max(n // 4, 1):])) ** 2 - noise)
        if not e[-1] > 0:
            return n
        end = max(end, int(np.argmax(e >= WINDOW_SHARE * e[-1])) + 1)
    return end


def coarse_record(data, free=False):
    """(record, D, W): the measurement's first W samples on every D-th sample. D > 1 when it
    is sampled at least SAMPLES_PER_CYCLE x D times faster than its content
    (:func:`content_frequency`); W < len(record) only for a ``free`` response (no measured
    input, no load or base motion of the model's own) whose first WINDOW_SHARE of energy above
    the noise ends before WINDOW_MAX of the record (:func:`response_window`) -- a forced
    record's energy is spread over it, and a sweep's end holds its highest frequencies. No
    coarse record has fewer than COARSE_MIN_SAMPLES samples. Channels are taken at the kept
    samples (the model is simulated exactly there); measured inputs are low-passed below the
    new Nyquist frequency first (zero-phase), since the integrators hold them linear between
    samples. What a scan and the least-squares iterations need, at a fraction of the cost: the
    step count of an adaptive integrator that ends every step on a sample halves with the
    samples (3-DOF chain: 2.4x cheaper at D = 2), and the exponential integrator of a model
    with joint laws, whose steps the laws set, costs in proportion to the time simulated."""
    n = len(data.x)
    if data.kind != "time" or n < COARSE_MIN_SAMPLES:
        return data, 1, n
    dt = float(data.x[1] - data.x[0])
    if np.max(np.abs(np.diff(data.x) - dt)) > 1e-6 * dt:
        return data, 1, n
    f_top = content_frequency(data)
    D = int(min(MAX_DECIMATION, n // COARSE_MIN_SAMPLES,
                np.floor(1.0 / (dt * SAMPLES_PER_CYCLE * f_top)) if f_top > 0 else 1))
    D = max(D, 1)
    W = n
    if free:
        W = max(response_window(data), COARSE_MIN_SAMPLES * D)
        W = W if W < WINDOW_MAX * n else n
    if D < 2 and W == n:
        return data, 1, n
    from scipy.signal import butter, sosfiltfilt
    inputs = {k: np.asarray(v, dtype=float) for k, v in data.inputs.items()}
    if D > 1:
        sos = butter(8, 0.8 / D, output="sos")    # 0.8 of the coarse Nyquist frequency
        inputs = {k: sosfiltfilt(sos, v) for k, v in inputs.items()}
    inputs = {k: v[:W:D] for k, v in inputs.items()}
    channels = {k: np.asarray(v)[:W:D] for k, v in data.channels.items()}
    return type(data)(data.kind, data.x[:W:D], channels, inputs, data.source), D, W
