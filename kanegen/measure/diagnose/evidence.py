"""Evidence sentences: for each candidate, what in the data points to its effect (decay
envelope, period drift, how the residual scales with the motion, resonance peaks, mode splits
in a rotating frame), read from :mod:`.features`. Frequencies in Hz, spin rates in rad/s.

The evidence is data first: a list of items (:func:`item`), each a feature of the record with
its value, what it would be with the effect and without it, and whether it supports the effect
(``supports``: True, False, or None for a plain fact such as the error); the sentence is
rendered from them (:func:`render`), an item that speaks against the effect said as such
("against: ..."). The numbers are also kept by name (:data:`QUANTITIES`,
``Candidate.quantities``). Period and decay features are read only from free responses (a
period means nothing in a swept forced response), amplitude exponents only where the record's
amplitude varies enough to tell."""
from __future__ import annotations

import numpy as np

from .candidates import COMPILED, LOCATED, located_at
from .features import frf_peaks, spectral_peaks, spin_rates
from .sensors import DELAY, PER_CHANNEL, SENSOR, TILT

# the numbers the sentences state, by name, with their units
QUANTITIES = {
    "peak_height_ratio": "measured / model resonance peak height of |H| (-)",
    "resonance_offset_percent": "mean offset of the model's FRF peaks from the measured (%)",
    "decay_measured": "last / first peak of the measured free decay (-)",
    "decay_model": "last / first peak of the model's free decay (-)",
    "residual_exponent": "how the residual scales with the window amplitude (-)",
    "period_drift": "relative change of the period as the motion decays (-)",
    "period_ratio": "measured / model period (-)",
    "amplitude_exponent": "how the error scales with the amplitude (-)",
    "resonance_gap_percent": "mean offset of the measured peaks from the reference's (%)",
    "spin_rate": "spin rate the resonances are compared at (rad/s)",
    "early_resonance_gap_percent": "the same offset earlier in the record (%)",
    "early_spin_rate": "mean spin rate earlier in the record (rad/s)",
    "measured_peaks_hz": "measured resonance peaks (Hz)",
    "reference_peaks_hz": "the reference model's resonance peaks (Hz)",
    "mode_split_hz": "largest gap between neighbouring measured peaks (Hz)",
    "phase_delay": "delay of the measured channels behind the model from the phase of their "
                   "cross-spectrum, linear in frequency (s)",
    "channel_ratio": "measured / model size of a channel, window by window (-)",
    "channel_offset": "mean of measured - model of a channel, relative to its rms (-)",
    "cross_axis_share": "share of another axis's acceleration in an accelerometer's residual "
                        "(rad)",
    "asymmetry": "(max + min) / (max - min) of the measured free response, about rest (-)",
    "error_before": "baseline mean NRMSE (-)",
    "error_after": "the candidate's mean NRMSE (-)",
}


def item(kind, value, with_effect, without, supports, text) -> dict:
    """One piece of evidence: the feature ``kind`` and its ``value``, what it would be with the
    effect (``expected_with_effect``) and without it (``expected_without``), whether it
    ``supports`` the effect (None: a plain fact), and its sentence."""
    if isinstance(value, (np.floating, np.integer)):
        value = float(value)
    return {"kind": kind, "value": value, "expected_with_effect": with_effect,
            "expected_without": without, "supports": None if supports is None else
            bool(supports), "text": text}


def render(items) -> str:
    """The evidence sentence: each item's text, "against: " before those that speak against
    the effect."""
    return "; ".join(("against: " if it["supports"] is False else "") + it["text"]
                     for it in items)


def hz(fs):
    """Frequencies as text: '1.000, 2.000 Hz'."""
    return ", ".join(f"{f:.3f}" for f in fs) + " Hz"


def peak_gap(fd, fr):
    """Mean relative offset (%) of each measured peak's nearest reference peak."""
    return float(np.mean([100 * (min(fr, key=lambda b: abs(b - a)) / a - 1) for a in fd]))


def _steady_part(spin, t):
    """Samples at (nearly) the top spin rate, or the last third of the record."""
    sel = spin >= 0.9 * spin.max() if spin.max() > 0 else np.ones(len(t), bool)
    if sel.sum() < len(t) // 4:
        sel = t >= t[0] + 2 * (t[-1] - t[0]) / 3
    return sel


# ----------------------------------------------------------------------------------------
# in a rotating frame
# ----------------------------------------------------------------------------------------
def _centrifugal_items(q, d, ref, who, t, spin, steady, peaks, W, freq=False):
    """Where the resonances sit against the reference at the top spin rate, and whether the
    gap grows with the spin rate (from earlier in the record); its numbers go into ``q``."""
    fd, fr = peaks(d[steady], t[steady]), peaks(ref[steady], t[steady])
    if not (fd and fr):
        return []
    gap = peak_gap(fd, fr)
    q.update(resonance_gap_percent=gap, spin_rate=W, measured_peaks_hz=list(map(float, fd)),
             reference_peaks_hz=list(map(float, fr)))
    # a peak is placed (parabola through its top) to about a tenth of a step of the frequency
    # grid -- an FRF's lines, a spectrum's 1 / duration of the stretch: a larger gap tells
    tt = t[steady]
    step = float(np.mean(np.diff(tt))) if freq else 1.0 / max(tt[-1] - tt[0], 1e-12)
    resolution = 10 * step / min(fd)
    out = [item("resonance_gap_percent", gap, f"beyond +-{resolution:.2g} % (a tenth of a "
                "step of the frequency grid): the centrifugal stiffening or softening moves "
                "the resonances",
                "0", abs(gap) > resolution,
                f"resonances sit {'high' if gap > 0 else 'low'}: {who} has "
                f"{hz(fr)}, the measurement {hz(fd)} ({gap:+.1f} %) at the spin rate "
                f"{W:.2f} rad/s")]
    early = (spin > 0.05 * spin.max()) & (spin <= 0.7 * spin.max()) & ~steady
    if early.sum() >= len(t) // 10:
        ad, ar = peaks(d[early], t[early]), peaks(ref[early], t[early])
        if ad and ar:
            g0 = peak_gap(ad, ar)
            w0 = float(np.mean(spin[early]))
            grows = abs(gap) > abs(g0)
            q.update(early_resonance_gap_percent=g0, early_spin_rate=w0)
            out.append(item("early_resonance_gap_percent", g0, f"smaller than {gap:+.1f} % "
                            "(the term grows with the spin rate squared)",
                            "the same at every spin rate (a wrong parameter)", grows,
                            f"{g0:+.1f} % at {w0:.2f} rad/s earlier in the record: the "
                            f"gap {'grows' if grows else 'does not grow'} with the spin "
                            "rate"))
    return out


def _coriolis_items(q, d, ref, who, t, steady, peaks, W):
    """Whether the measured modes split (by twice the spin rate) where the reference's do not;
    its numbers go into ``q``."""
    fd, fr = peaks(d[steady], t[steady]), peaks(ref[steady], t[steady])
    if fd and fr:
        q.update(spin_rate=W, measured_peaks_hz=list(map(float, fd)),
                 reference_peaks_hz=list(map(float, fr)))
    if len(fd) > len(fr) and len(fd) >= 2:
        gaps = np.diff(fd)
        k = int(np.argmax(gaps))
        q["mode_split_hz"] = float(gaps[k])
        return [item("mode_split_hz", float(gaps[k]), f"twice the spin rate, "
                     f"{2 * W / (2 * np.pi):.3f} Hz", "no split", True,
                     f"mode pairs split in the rotating frame: the measurement has peaks at "
                     f"{hz(fd)} where {who} has {hz(fr)}; split {gaps[k]:.3f} Hz, twice "
                     f"the spin rate {2 * W / (2 * np.pi):.3f} Hz")]
    if fd and fr:
        return [item("mode_split_hz", 0.0, f"twice the spin rate, {2 * W / (2 * np.pi):.3f} "
                     "Hz", "no split", False,
                     f"no mode split beyond {who}'s: measured peaks {hz(fd)}, model "
                     f"{hz(fr)}")]
    return []


def rotation_evidence(q, c, data, baseline, variants, base_p, channel, without):
    """Items on the resonances in a rotating frame: the measured spectrum against the model
    without the effect (the baseline, or for a pair the other effect's fitted single); their
    numbers go into ``q``."""
    t = data.x
    model = variants.get()
    effects = c.effect.split("+")
    freq = data.kind == "frequency"
    if freq:   # a transfer function: its peaks, at the (constant) spin rate of the model
        spin = np.full(len(t), spin_rates(model, base_p, [0.0])[0])
        d = np.abs(data.channels[channel])

        def peaks(x, f, count=4):   # the resonance peaks of |H|
            return frf_peaks(x, f, count=count)
    else:
        spin = spin_rates(model, base_p, t)
        d = np.real(data.channels[channel])
        peaks = spectral_peaks
    steady = np.ones(len(t), bool) if freq else _steady_part(spin, t)
    W = float(np.mean(spin[steady]))
    conv = np.abs if freq else np.real

    def reference(effect):
        other = [e for e in effects if e != effect]
        if other and without is not None:
            sim = without(c, other)
            if sim is not None:
                return conv(sim[channel]), f"the model with {other[0]} alone"
        return conv(baseline.model[channel]), "the model"
    items = []
    if "centrifugal" in effects:
        items += _centrifugal_items(q, d, *reference("centrifugal"), t, spin, steady, peaks, W,
                                    freq)
    if "coriolis" in effects:
        items += _coriolis_items(q, d, *reference("coriolis"), t, steady, peaks, W)
    return items


# ----------------------------------------------------------------------------------------
# the sentences of one candidate
# ----------------------------------------------------------------------------------------
def _frf_items(q, effects, f, data, baseline):
    """Transfer functions: the resonance peak's height (damping) and position (gravity)."""
    out = []
    ch = f["channel"]
    fd, fm = frf_peaks(data.channels[ch], data.x), frf_peaks(baseline.model[ch], data.x)
    if "viscous_damping" in effects and fd and fm:
        hd, hm = np.max(np.abs(data.channels[ch])), np.max(np.abs(baseline.model[ch]))
        q["peak_height_ratio"] = float(hd / hm)
        out.append(item("peak_height_ratio", hd / hm, "below 1 (a damper lowers the peak)",
                        "1", bool(hd < hm),
                        f"the measured resonance peak is {hd / hm:.3g} x the model's height: "
                        f"{'more' if hd < hm else 'less'} damping"))
    if "gravity" in effects and fd and fm:
        gap = peak_gap(fd, fm)   # > 0: the model's resonances sit above the measured ones
        q.update(resonance_offset_percent=gap, measured_peaks_hz=list(map(float, fd)),
                 reference_peaks_hz=list(map(float, fm)))
        out.append(item("resonance_offset_percent", gap, "not 0 (gravity's stiffness moves "
                        "the resonances)", "0", abs(gap) > 1.0,
                        f"the model's resonances {hz(fm)} sit {gap:+.1f} % off the measured "
                        f"{hz(fd)}" + (": a restoring force the model lacks" if gap < 0
                                       else "")))
    return out


def _decay_items(q, effects, f, decay_d, decay_m):
    """A free decay: how the measured and modelled oscillations decay (a damper), and the
    envelope's shape (friction: linear)."""
    out = []
    if "viscous_damping" in effects and decay_d is not None and decay_m is not None:
        if decay_d < 1:
            q.update(decay_measured=float(decay_d), decay_model=float(decay_m))
            out.append(item("decay_ratio", decay_d, f"below the model's {decay_m:.2f} (it "
                            "decays faster)", f"the model's {decay_m:.2f}",
                            bool(decay_d < decay_m),
                            f"the measured oscillation decays to {decay_d:.2f} of its first "
                            f"peak, the model's to {decay_m:.2f}"))
        else:
            out.append(item("decay_ratio", decay_d, "below 1", "1", False,
                            "the measured oscillation does not decay"))
    if "coulomb_friction" in effects and decay_d is not None and decay_d < 1 and \
            f.get("envelope"):
        env = f["envelope"]
        out.append(item("decay_envelope", env, "linear (a force of fixed size)",
                        "exponential (a force proportional to the rate)",
                        None if env == "either" else env == "linear",
                        "the decay is too short to tell a linear envelope from an exponential"
                        if env == "either" else f"decay envelope is {env}" +
                        (", not exponential" if env == "linear" else "")))
    return out


EXPECTED_EXPONENT = {"cubic_stiffness": ("above 1.3 (a stiffness that grows with amplitude)",
                                         lambda e: e > 1.3),
                     "large_motion": ("above 1.3 (terms of higher order in the motion)",
                                      lambda e: e > 1.3),
                     "coulomb_friction": ("below 0.7 (a force of fixed size)",
                                          lambda e: e < 0.7),
                     "quadratic_damping": ("above 1.3 (a force growing with the speed "
                                           "squared)", lambda e: e > 1.3),
                     "backlash": ("below 0.7 (a gap tells most at small amplitude)",
                                  lambda e: e < 0.7)}


def _forced_items(q, c, effects, f):
    """A forced response: how the residual scales with the response (a nonlinear force)."""
    expo = f.get("residual_exponent")
    out = []
    if not f.get("forced") or expo is None:
        return out
    after = ", after the refit" if c.refitted else ""
    for e in effects:
        if e not in EXPECTED_EXPONENT:
            continue
        q["residual_exponent"] = float(expo)
        expect, test = EXPECTED_EXPONENT[e]
        if expo > 1.3:
            text = (f"the residual grows faster than the response (exponent {expo:.2f} "
                    f"against the window amplitude{after}): a force not proportional to the "
                    "motion")
        elif expo < 0.7:
            text = (f"the residual is relatively largest where the response is small "
                    f"(exponent {expo:.2f}{after}): a force of fixed size")
        else:
            text = (f"the residual scales with the response (exponent {expo:.2f}{after}): "
                    "no amplitude dependence seen")
        out.append(item("residual_exponent", expo, expect, "about 1 (a wrong parameter of a "
                        "linear model)", bool(test(expo)), text))
    return out


def _period_items(q, effects, f, ratio, drift):
    """A free response's period: its drift as the amplitude decays (cubic spring, large
    motion), its ratio to the model's (large motion, gravity); and the error's growth with
    amplitude (large motion)."""
    out = []
    if "cubic_stiffness" in effects and drift is not None:
        q["period_drift"] = float(drift)
        out.append(item("period_drift", drift, "beyond +-1 % (the frequency depends on "
                        "amplitude)", "0", abs(drift) > 0.01,
                        f"oscillation period changes by {100 * drift:+.1f} % as the amplitude "
                        "decays" + (": the frequency depends on amplitude"
                                    if abs(drift) > 0.01 else
                                    " (no amplitude dependence seen)")))
    if "backlash" in effects and drift is not None:
        q["period_drift"] = float(drift)
        out.append(item("period_drift", drift, "above +1 % (a gap weighs more as the amplitude "
                        "decays: the period lengthens)", "0", drift > 0.01,
                        f"oscillation period changes by {100 * drift:+.1f} % as the amplitude "
                        "decays" + (": it lengthens, as with a gap" if drift > 0.01 else "")))
    if "large_motion" in effects:
        expo = f.get("amplitude_exponent")
        if expo is not None:
            q["amplitude_exponent"] = float(expo)
            out.append(item("amplitude_exponent", expo, "above 1.3", "about 1", expo > 1.3,
                            f"error {'grows' if expo > 1.3 else 'does not grow'} faster than "
                            f"the amplitude (exponent {expo:.2f})"))
        if ratio is not None:
            q["period_ratio"] = float(ratio)
            off = abs(ratio - 1) > 0.005
            out.append(item("period_ratio", ratio, "not 1 (the period changes with "
                            "amplitude: a pendulum's lengthens)", "1", off,
                            f"the measured period is {ratio:.3f} x the model's" +
                            (" (it lengthens at large amplitude)" if ratio > 1.005 else
                             " (it shortens at large amplitude)" if ratio < 0.995 else "")))
        if drift is not None:
            q["period_drift"] = float(drift)
            out.append(item("period_drift", drift, "beyond +-0.5 %", "0", abs(drift) > 0.005,
                            f"the measured period changes by {100 * drift:+.1f} % as the "
                            "motion decays"))
    if "gravity" in effects and ratio is not None:
        q["period_ratio"] = float(ratio)
        steady = drift is not None and abs(drift) < 0.01
        out.append(item("period_ratio", ratio, "not 1 at every amplitude (a restoring force "
                        "the model lacks)", "1", abs(ratio - 1) > 0.005,
                        f"the measured period is {ratio:.3f} x the model's" +
                        (" at every amplitude" if steady else "") +
                        (": a missing restoring force" if ratio < 1 else "")))
    return out


# ----------------------------------------------------------------------------------------
# sensor faults: read from the measured channels against the model without them
# ----------------------------------------------------------------------------------------
WINDOWS = 4     # a gain or offset is constant: the same in each quarter of the record


def _phase_delay(data, reference):
    """(delay s, band Hz) of the measured channels behind ``reference`` (name -> samples): the
    slope of the phase of their cross-spectrum (a transfer function: of their ratio) against
    the angular frequency, weighted by its size and coherence, where the coherence exceeds
    0.9; None when no band qualifies."""
    from scipy.signal import coherence, csd
    num = den = 0.0
    lo, hi = np.inf, 0.0
    for ch, d in data.channels.items():
        m = reference.get(ch)
        if m is None:
            continue
        if data.kind == "frequency":
            f = np.asarray(data.x, dtype=float)
            ratio = np.asarray(d) / np.where(np.abs(m) > 0, m, np.inf)
            w = np.abs(m) ** 2
            phase = np.angle(ratio)
        else:
            fs = 1.0 / float(data.x[1] - data.x[0])
            seg = int(min(len(d), max(256, 2 ** int(np.log2(max(len(d) // 8, 1))))))
            f, P = csd(np.real(m), np.real(d), fs=fs, nperseg=seg)
            _, coh = coherence(np.real(m), np.real(d), fs=fs, nperseg=seg)
            w = np.abs(P) * (coh > 0.9)
            phase = np.angle(P)
        w = np.where((f > 0) & (np.abs(phase) < 0.5 * np.pi), w, 0.0)
        if not np.any(w > 1e-3 * np.max(w, initial=0.0)):
            continue
        sel = w > 1e-3 * np.max(w)
        om = 2 * np.pi * f
        num += float(np.sum(w[sel] * phase[sel] * om[sel]))
        den += float(np.sum(w[sel] * om[sel] ** 2))
        lo, hi = min(lo, float(f[sel].min())), max(hi, float(f[sel].max()))
    return (-num / den, (lo, hi)) if den > 0 else (None, None)


def _windows(n):
    edges = np.linspace(0, n, WINDOWS + 1).astype(int)
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def _tilt_items(q, p, data, reference, vectors):
    """A misaligned accelerometer reads a share of the other axes' acceleration: the share of
    each that the measured-minus-model residual holds (least squares), against the fitted."""
    out, shares = [], {}
    for name, v in p.items():
        if not name.startswith(TILT):
            continue
        ch, axis = name[len(TILT):].rsplit(".", 1)
        if ch not in data.channels or ch not in reference or ch not in (vectors or {}):
            continue
        other = np.real(vectors[ch][:, "xyz".index(axis)])
        r = np.real(np.asarray(data.channels[ch]) - np.asarray(reference[ch]))
        share = float(r @ other / max(other @ other, 1e-300))
        shares[name] = share
        agrees = v != 0 and np.sign(share) == np.sign(v) and abs(share - v) <= 0.5 * abs(v)
        out.append(item("cross_axis_share", share, f"the fitted tilt, {v:+.4g} rad", "0",
                        agrees, f"the residual of {ch} holds {share:+.4g} x the {axis} "
                        "acceleration of its point"))
    if shares:
        q["cross_axis_share"] = shares
    return out


def _sensor_items(q, c, data, reference, vectors=None, groups_of=None):
    """Items of a sensor candidate: a delay's phase growing linearly with frequency, a gain's
    constant ratio and an offset's constant mean, window by window, read from the data against
    the model without the fault (``reference``: the refit's channels)."""
    out = []
    if reference is None:
        return out
    groups_of = groups_of or {}
    p = c.parameters
    out += _tilt_items(q, p, data, reference, vectors)
    for name in [n for n in p if n.startswith(DELAY)]:
        group = name[len(DELAY) + 1:]       # "" for the delay of every channel
        chans = {ch: v for ch, v in reference.items() if not group or
                 groups_of.get(ch) == group}
        tau, band = _phase_delay(data, chans)
        if tau is not None:
            fit = p[name]
            q.setdefault("phase_delay", {})[name] = float(tau)
            agrees = fit != 0 and np.sign(tau) == np.sign(fit) and abs(tau - fit) <= 0.5 * abs(fit)
            who = f"the {group}" if group else "the measured channels"
            out.append(item("phase_delay", tau, f"the fitted delay, {1e3 * fit:.3g} ms", "0",
                            agrees, f"{who} lag the model by a phase growing linearly with "
                            f"frequency: {1e3 * tau:.3g} ms from {band[0]:.3g}-{band[1]:.3g} "
                            "Hz"))
    gains, offsets = PER_CHANNEL["sensor_gain"], PER_CHANNEL["sensor_offset"]
    ratios, means = {}, {}
    for name, v in p.items():
        ch = name[len(gains):] if name.startswith(gains) else \
            name[len(offsets):] if name.startswith(offsets) else None
        if ch is None or ch not in data.channels or ch not in reference:
            continue
        d, m = np.asarray(data.channels[ch]), np.asarray(reference[ch])
        parts = _windows(len(d))
        if name.startswith(gains):
            r = np.array([float(np.real(np.vdot(m[s], d[s])) / max(np.vdot(m[s], m[s]).real,
                                                                  1e-300)) for s in parts])
            ratios[ch] = float(np.mean(r))
            steady = abs(np.mean(r) - 1) > 3 * np.std(r) and np.sign(np.mean(r) - 1) == \
                np.sign(v)
            out.append(item("channel_ratio", float(np.mean(r)), f"{1 + v:.4g} in every window "
                            "(a calibration error)", "1", steady,
                            f"{ch} reads {np.mean(r):.4g} x the model in each "
                            f"{'quarter of the record' if data.kind == 'time' else 'band'} "
                            f"({r.min():.4g}-{r.max():.4g})" + (": a constant ratio" if steady
                                                              else "")))
        else:
            size = max(float(np.sqrt(np.mean(np.abs(d) ** 2))), 1e-300)
            o = np.array([float(np.mean(np.real(d[s] - m[s]))) / size for s in parts])
            means[ch] = float(np.mean(o))
            steady = abs(np.mean(o)) > 3 * np.std(o) and np.sign(np.mean(o)) == np.sign(v)
            out.append(item("channel_offset", float(np.mean(o)), "the same in every window "
                            "(a constant offset)", "0", steady,
                            f"{ch} sits {100 * np.mean(o):+.3g} % of its rms off the model in "
                            f"each quarter of the record ({100 * o.min():+.3g} to "
                            f"{100 * o.max():+.3g} %)" + (": a constant offset" if steady
                                                          else "")))
    if ratios:
        q["channel_ratio"] = ratios
    if means:
        q["channel_offset"] = means
    return out


def _asymmetry_items(q, d, m, channel):
    """A free response swings further to one side than to the other (a spring stiffer on one
    side of rest) where the model's does not."""
    def asym(x):
        span = float(np.max(x) - np.min(x))
        return float(np.max(x) + np.min(x)) / span if span > 0 else 0.0
    a, a_m = asym(d), asym(m)
    q["asymmetry"] = a
    lopsided = abs(a - a_m) > 0.05
    return [item("asymmetry", a, f"away from the model's {a_m:+.3f} (one side stiffer)",
                 f"the model's {a_m:+.3f}", lopsided,
                 f"{channel} swings " + ("further to one side" if lopsided else
                                         "alike to both sides") +
                 f": (max + min) / (max - min) = {a:+.3f}, the model's {a_m:+.3f}")]


def evidence_items(c, f, e0, data=None, baseline=None, variants=None, base_p=None,
                   without=None, reference=None, vectors=None, groups=None) -> tuple:
    """The evidence of candidate ``c`` from the features ``f`` (the baseline error ``e0`` to
    the candidate's last): (items, {quantity: value}), the numbers by their names in
    :data:`QUANTITIES`; ``without(c, keep)``: the channels with only the effects ``keep`` of
    a candidate (the reference for a pair's rotation terms); ``reference``: the refit's
    channels (what a sensor fault is read against). A forced record gives no period or decay
    items."""
    q = {}
    decay_d, decay_m = f.get("decay_data"), f.get("decay_model")
    drift, ratio = f.get("period_drift"), f.get("period_ratio")
    if f.get("forced"):   # a forced response has no free decay or period to read
        decay_d = decay_m = drift = ratio = None
    effects = c.effect.split("+")
    if data is not None and data.kind == "frequency":
        items = _frf_items(q, effects, f, data, baseline)
    else:
        items = _decay_items(q, effects, f, decay_d, decay_m)
    items += _forced_items(q, c, effects, f)
    items += _period_items(q, effects, f, ratio, drift)
    if "bilinear_stiffness" in effects and data is not None and baseline is not None and \
            data.kind == "time" and not f.get("forced") and f.get("channel") in data.channels:
        items += _asymmetry_items(q, np.real(data.channels[f["channel"]]),
                                  np.real(baseline.model[f["channel"]]), f["channel"])
    if c.negligible:
        items.append(item("fitted_value", 0.0, "a value of the order of its probe scale",
                          "0", False, "its fitted value is negligible: the gain is not its "
                          "own (it comes from the refit)"))
    if "compliant_joint" in effects and data is not None:
        from .compliant import extra_resonance_items
        items += extra_resonance_items(c, data, reference)
    if any(e in SENSOR for e in effects) and data is not None:
        items += _sensor_items(q, c, data, reference if reference is not None else
                               baseline.model if baseline is not None else None, vectors,
                               groups)
    if any(e in COMPILED for e in effects) and data is not None:
        items += rotation_evidence(q, c, data, baseline, variants, base_p, f["channel"],
                                   without)
    q.update(error_before=float(e0), error_after=float(c.error))
    items.append(item("error", [float(e0), float(c.error)], "near the noise level",
                      "the refit's", None, f"error {e0:.3f} -> {c.error:.3f}"))
    return items, q


def evidence(c, f, e0, **kw) -> tuple:
    """(sentence, items, {quantity: value}) of candidate ``c``: see :func:`evidence_items`."""
    items, q = evidence_items(c, f, e0, **kw)
    return render(items), items, q


def with_location(c, located):
    """The candidate's evidence with where its per-coordinate effects were located first
    (``located``: effect -> the screening's sentence): a ``location`` item (a fact) is put
    before its items, and the sentence rendered again."""
    where = []
    for e in c.effect.split("+"):
        if e in located:
            at = [located_at(n) for n in c.parameters if n.startswith(LOCATED[e])] \
                if e in LOCATED else [c.released]
            where.append(item("location", at, "", "", None,
                              f"located at {', '.join(at)} ({located[e]})"))
    c.items = where + list(c.items)
    return render(c.items)
