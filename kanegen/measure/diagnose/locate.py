"""Scales of a diagnosis: the measurement's noise level (the error a perfect model leaves),
the probe scale of each candidate parameter (its typical size), and where a per-coordinate
effect acts (a score test at each coordinate)."""
from __future__ import annotations

import numpy as np

from .candidates import located_at, parameter_bounds
from .fit import FAILURES
from .sensors import is_sensor_parameter

MAX_LOCAL = 3      # a per-coordinate effect is fitted at its most telling coordinates first


# ----------------------------------------------------------------------------------------
# noise
# ----------------------------------------------------------------------------------------
def _mad(x) -> float:
    return 1.4826 * float(np.median(np.abs(x - np.median(x))))


def _unevenness(v, big) -> float:
    """How differently a residual spreads where the signal is large (``big``) and small."""
    lo, hi = _mad(v[~big]), _mad(v[big])
    return abs(np.log(hi / lo)) if lo > 0 and hi > 0 else np.inf


def _removed_noise(x, size=None) -> float:
    """The rms white-noise standard deviation of a sampled signal, from what a local cubic
    (Savitzky-Golay) filter removes: the residual at a sample keeps 1 - h of the noise
    variance, h the filter's central weight; the spread by the median absolute deviation
    (robust to the few samples where a sharp resonance or a fast oscillation leaks signal
    into the residual). Two laws are told apart: additive noise (one spread everywhere) and
    noise proportional to the signal's size (``size``, default the smoothed |x|: 1 % of |H| at
    every line of an FRF) -- the one whose normalised residual spreads alike where the signal
    is large and where it is small; for the proportional law the result is its rms over the
    record, as the NRMSE sees it. Over filter windows of 5..11 samples the smallest estimate
    (the least signal leaked)."""
    from scipy.signal import savgol_coeffs, savgol_filter
    best = np.inf
    for w in (5, 7, 9, 11):
        if w > len(x):
            break
        smooth = savgol_filter(x, w, 3)
        r = (x - smooth) / np.sqrt(1 - float(savgol_coeffs(w, 3)[w // 2]))
        mag = np.abs(smooth) if size is None else np.asarray(size)
        big = mag >= np.median(mag)
        estimate = _mad(r)
        if np.count_nonzero(mag > 0) == len(mag) and big.sum() >= 8 and (~big).sum() >= 8:
            rel = r / mag
            if _unevenness(rel, big) < _unevenness(r, big):
                estimate = _mad(rel) * float(np.sqrt(np.mean(mag ** 2)))
        best = min(best, estimate)
    return best


def noise_level(data) -> float:
    """Measurement noise relative to the signal (mean over channels of sigma / rms), additive
    or proportional to the signal alike."""
    levels = []
    for d in data.channels.values():
        d = np.real(d)
        s = _removed_noise(d)
        if np.isfinite(s):
            levels.append(s / max(np.sqrt(np.mean(d ** 2)), 1e-300))
    return float(np.mean(levels)) if levels else 0.0


def frf_noise_level(data) -> float:
    """Measurement noise of transfer functions relative to their rms magnitude, from what a
    smoothing filter along frequency removes from the real and imaginary parts (see
    :func:`_removed_noise`: robust to the few lines a sharp resonance spans, and right for
    noise proportional to |H| as for additive noise)."""
    levels = []
    from scipy.signal import savgol_filter
    for d in data.channels.values():
        # noise proportional to the response is proportional to |H|, in both parts
        size = np.abs(savgol_filter(d.real, 7, 3) + 1j * savgol_filter(d.imag, 7, 3)) \
            if len(d) >= 7 else None
        sr, si = _removed_noise(d.real, size), _removed_noise(d.imag, size)
        if np.isfinite(sr) and np.isfinite(si):
            levels.append(np.sqrt(sr ** 2 + si ** 2) /
                          max(np.sqrt(np.mean(np.abs(d) ** 2)), 1e-300))
    return float(np.mean(levels)) if levels else 0.0


# ----------------------------------------------------------------------------------------
# parameter scales
# ----------------------------------------------------------------------------------------
def probe_scale(name, model, data, motion, lin):
    """Typical size of a candidate parameter from the model's own linear dynamics: critical
    damping 2 sqrt(k m), a Coulomb level of k q_rms, a cubic spring doubling k at q_rms. q_rms:
    the coordinate's measured rms, or for an unmeasured one the rms of its motion in the
    baseline simulation (``motion``, samples x n) -- about its rest value for the cubic spring
    (which acts on the deflection from rest), about its mean for the friction level; ``motion``
    is None for frequency data. ``lin``: the model's linearisation. g_fit: 9.81 m/s^2."""
    coord = name.split("_", 1)[1] if "_" in name else ""
    i = model.coordinates.index(coord) if coord in model.coordinates else 0
    m_i = float(lin.M[i, i])
    k_i = float(lin.K[i, i])
    if k_i <= 0:
        k_i = m_i * (2 * np.pi * 1.0) ** 2
    q = data.channels.get(coord)
    prefix = name.split("_", 1)[0]
    if q is not None:
        q_rms = float(np.sqrt(np.mean(np.real(q) ** 2)))
    elif motion is not None and coord in model.coordinates:
        qi = motion[:, i]
        ref = model.rest_position()[i] if prefix in ("k3", "gap", "dk") else np.mean(qi)
        q_rms = float(np.sqrt(np.mean((qi - ref) ** 2)))
    else:
        q_rms = 0.1
    q_rms = max(q_rms, 1e-9)
    # a quadratic damper critical at the rms speed w q_rms (w^2 = k/m): c2 = 2 m / q_rms; a
    # gap of half the rms deflection; a bilinear spring's extra stiffness of the joint's own
    scale = {"c": 2 * np.sqrt(k_i * m_i), "Fc": k_i * q_rms, "k3": k_i / q_rms ** 2,
             "c2": 2 * m_i / q_rms, "gap": 0.5 * q_rms, "dk": k_i}.get(prefix, 1.0)
    if name == "g_fit":
        scale = 9.81
    return scale


# ----------------------------------------------------------------------------------------
# where a per-coordinate effect acts
# ----------------------------------------------------------------------------------------
def _gains(r0, steps, cols, names):
    """Each candidate parameter's share of the residual ``r0`` its Jacobian column explains
    beyond the uncertain parameters' columns (projected off them); 0 where a fit would need a
    negative value of a parameter bounded at zero. Returns (gains, whether there were
    uncertain columns)."""
    rr = float(r0 @ r0) or 1.0
    JU = [c for c, (n, _) in zip(cols, steps, strict=False) if n not in names and c is not None]
    Q = np.linalg.qr(np.column_stack(JU))[0] if JU else np.zeros((len(r0), 0))
    gains = {}
    for (n, _), J in zip(steps, cols, strict=False):
        if n not in names:
            continue
        if J is None:
            gains[n] = 0.0
            continue
        J = J - Q @ (Q.T @ J)
        jj = float(J @ J)
        a = -float(J @ r0) / jj if jj > 0 else 0.0
        ok = jj > 0 and np.isfinite(a) and not (a < 0 and parameter_bounds(n)[0] >= 0)
        gains[n] = float(J @ r0) ** 2 / (jj * rr) if ok else 0.0   # a negative damper: none
    return gains, bool(JU)


def screen_coordinates(fitter, model, names, ref_p, ref_x, linear, scales, uncertain, pool):
    """The coordinates where a per-coordinate effect tells most (a score test): at the refit of
    the uncertain parameters (``ref_p``, ``ref_x``), the share of its residual that a small
    step of each candidate parameter (1 % of its probe scale) explains to first order, beyond
    what the uncertain parameters can (its Jacobian column is projected off theirs): a spring
    that only stiffens a joint at the operating point is a refit, not a located effect. One
    simulation a parameter, two at a time. Keeps those within a tenth of the best (at most
    MAX_LOCAL); returns (names kept, a sentence on the shares, the largest share)."""
    r0 = fitter.residual(model, ref_p, linear, ref_x)[0]

    def column(item):
        n, step = item
        try:
            with np.errstate(all="ignore"):
                r = fitter.residual(model, {**ref_p, n: ref_p[n] + step}, linear, ref_x)[0]
        except FAILURES:
            return None
        col = (r - r0) / step
        return col if np.all(np.isfinite(col)) else None
    steps = [(u, 0.01 * ref_p[u]) for u in uncertain if ref_p[u]] + \
        [(n, 0.01 * scales[n]) for n in names]
    cols = list(pool.map(column, steps))
    gains, refitted = _gains(r0, steps, cols, names)
    order = sorted(names, key=lambda n: -gains[n])
    top = gains[order[0]]
    keep = [n for n in order if top > 0 and gains[n] >= 0.1 * top][:MAX_LOCAL] or order[:1]
    shown = ", ".join(f"{located_at(n)} {100 * gains[n]:.0f} %" for n in order[:4])
    beyond = " beyond a refit" if refitted else ""
    where = "channels" if is_sensor_parameter(names[0]) else "coordinates"
    shares = (f"share of the residual a small amount of it explains{beyond}, of {len(names)} "
              f"{where}: {shown}")
    return keep, shares, top
