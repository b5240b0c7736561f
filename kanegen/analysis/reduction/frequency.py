"""Frequency-domain points and measures shared by the reduction methods and the checks:
the default band, resonance peaks, phase crossovers, the seed's matching points, the error of
R against G over a band, and the gain margin.

Frequencies are in Hz (``freqs_hz``, ``*_hz``); the callables G, R, H are evaluated at
s = j 2 pi f (rad/s).
"""
from __future__ import annotations

import math

import numpy as np


def default_grid(tf):
    """600 frequencies (Hz, geometric) from a third of the lowest pole's |lambda| / 2 pi to
    30 times it."""
    lam = np.abs(tf.poles())
    lam = lam[lam > 0]
    fmin = lam.min() / (2 * np.pi)
    return np.geomspace(fmin / 3, fmin * 30, 600)


def crossover_grid(freqs_hz, count=800):
    """``count`` frequencies (Hz, geometric) from the band's lowest positive frequency to
    10 x its highest: where to look for phase crossovers (often above the band)."""
    f = np.asarray(freqs_hz, float)
    lo = f[f > 0][0]
    return np.geomspace(lo, 10 * f[-1], count)


def phase_crossovers(H, freqs_hz):
    """Frequencies (Hz) where H(j 2 pi f) is real and negative (phase -180 deg mod 360),
    refined by root finding on Im H; most critical (largest |H|) first."""
    from scipy.optimize import brentq  # heavy import (scipy.optimize)
    f = np.asarray(freqs_hz, float)
    v = H(2j * np.pi * f)
    out = []
    for k in range(len(f) - 1):
        if v.imag[k] == 0 and v.real[k] < 0:
            out.append(float(f[k]))
        elif v.imag[k] * v.imag[k + 1] < 0 and (v.real[k] < 0 or v.real[k + 1] < 0):
            fc = brentq(lambda x: H(2j * np.pi * x).imag, f[k], f[k + 1], xtol=1e-12)
            if H(2j * np.pi * fc).real < 0:
                out.append(float(fc))
    return sorted(out, key=lambda x: -abs(H(2j * np.pi * x)))


def resonance_peaks(tf, freqs_hz):
    """Peaks (Hz, largest |G| first) of |G| on the grid ``freqs_hz`` (an array), refined by
    bounded maximisation between the neighbouring grid points. Cached on ``tf``."""
    f = freqs_hz
    key = ("peaks", float(f[0]), float(f[-1]), len(f))
    return tf.cached(key, lambda: _refined_peaks(tf, f))


def _refined_peaks(tf, f):
    from scipy.optimize import minimize_scalar  # heavy imports (scipy.optimize, .signal)
    from scipy.signal import find_peaks
    mag = np.abs(tf.frequency_response(f))
    idx, _ = find_peaks(mag)
    peaks = []
    for k in idx[np.argsort(mag[idx])[::-1]]:
        lo, hi = f[max(k - 1, 0)], f[min(k + 1, len(f) - 1)]
        res = minimize_scalar(lambda x: -abs(tf(2j * np.pi * x)), bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-10 * hi})
        peaks.append(float(res.x))
    return peaks


def select_frequencies(tf, m, freqs_hz, crossover_hz=None):
    """The seed's "desirable points": the peaks of |G| on ``freqs_hz`` (largest first) and the
    phase-crossover frequencies (G real negative, phase -180 deg mod 360, which set the gain
    margin of a loop around G), searched on ``crossover_hz`` (default: from the band's
    lowest frequency to 10 x its highest, since a structure's phase often crosses -180 deg
    only above the band); interleaved peak, crossover, peak, ..., refined beyond the grid
    (local maximisation, root of Im G); filled, if fewer than m exist, with frequencies
    spread geometrically over the band. Returns m frequencies (Hz, ascending) and kinds."""
    f = np.asarray(freqs_hz, float)
    peaks = resonance_peaks(tf, f)
    cross = phase_crossovers(tf, crossover_grid(f) if crossover_hz is None else crossover_hz)
    chosen, kinds = [], []
    pool = []
    for k in range(max(len(peaks), len(cross))):
        if k < len(peaks):
            pool.append((peaks[k], "peak"))
        if k < len(cross):
            pool.append((cross[k], "phase crossover"))
    for fr, kind in pool:
        if len(chosen) == m:
            break
        if all(abs(fr - c) > 1e-3 * fr for c in chosen):
            chosen.append(fr)
            kinds.append(kind)
    if len(chosen) < m:
        for fr in np.geomspace(f[0] if f[0] > 0 else f[1], f[-1], m + 2)[1:-1]:
            if len(chosen) == m:
                break
            if all(abs(np.log(fr / c)) > 0.05 for c in chosen):
                chosen.append(float(fr))
                kinds.append("fill")
    order = np.argsort(chosen)
    return [chosen[k] for k in order], [kinds[k] for k in order]


def frequency_error(G, R, freqs_hz) -> dict:
    """Error of R against G over a band (both callables of s, or arrays of values).

    ``rel_to_peak`` = max_f |G - R| / max_f |G| (an H-infinity norm estimate on the grid,
    normalised); ``rel_pointwise`` = max_f |G - R| / |G|; ``abs`` = max_f |G - R|."""
    f = np.asarray(freqs_hz, float)
    g = G if isinstance(G, np.ndarray) else G(2j * np.pi * f)
    r = R if isinstance(R, np.ndarray) else R(2j * np.pi * f)
    e = np.abs(g - r)
    return {"abs": float(e.max()), "rel_to_peak": float(e.max() / np.abs(g).max()),
            "rel_pointwise": float(np.max(e / np.abs(g)))}


def gain_margin(H, freqs_hz):
    """(gain margin, phase-crossover frequency Hz) of a loop transfer H: the smallest 1/|H|
    where H is real negative on the grid (refined); (inf, None) when it never is."""
    cross = phase_crossovers(H, freqs_hz)
    if not cross:
        return math.inf, None
    return 1 / abs(H(2j * np.pi * cross[0])), cross[0]
