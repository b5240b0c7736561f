"""ISO 2631-1 (1997) frequency weighting W_k (vertical, seated/standing whole-body vibration).

The weighting is the product of four analogue filters (the standard's Annex A):
band limiting (high-pass at f1 = 0.4 Hz, low-pass at f2 = 100 Hz, both Q = 1/sqrt 2),
acceleration-velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and upward step
(f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91). Accelerations in m/s^2, frequencies in Hz.
"""
from __future__ import annotations

import numpy as np

WK = {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91,
      "f6": 3.35, "Q6": 0.91}


def wk_response(freqs_hz) -> np.ndarray:
    """Complex W_k(j 2 pi f) at the given frequencies (Hz)."""
    f = np.asarray(freqs_hz, dtype=float)
    s = 2j * np.pi * f
    w = {k: 2 * np.pi * v for k, v in WK.items() if k.startswith("f")}
    q1 = 1 / np.sqrt(2)
    high = s ** 2 / (s ** 2 + w["f1"] * s / q1 + w["f1"] ** 2)
    low = w["f2"] ** 2 / (s ** 2 + w["f2"] * s / q1 + w["f2"] ** 2)
    trans = (1 + s / w["f3"]) / (1 + s / (w["f4"] * WK["Q4"]) + (s / w["f4"]) ** 2)
    step = ((1 + s / (w["f5"] * WK["Q5"]) + (s / w["f5"]) ** 2)
            / (1 + s / (w["f6"] * WK["Q6"]) + (s / w["f6"]) ** 2) * (w["f5"] / w["f6"]) ** 2)
    return high * low * trans * step


def weighted_rms(t, acceleration) -> float:
    """W_k-weighted RMS acceleration (m/s^2) of a uniformly sampled record, weighting applied
    in the frequency domain (the record is treated as one period)."""
    t = np.asarray(t, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    dt = t[1] - t[0]
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0):
        raise ValueError("weighted_rms needs uniformly sampled data")
    A = np.fft.rfft(a - a.mean())
    f = np.fft.rfftfreq(len(a), dt)
    aw = np.fft.irfft(A * wk_response(f), n=len(a))
    return float(np.sqrt(np.mean(aw ** 2)))
