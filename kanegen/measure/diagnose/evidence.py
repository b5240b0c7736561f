"""Evidence sentences: for each candidate, what in the data points to its effect (decay
envelope, period drift, how the residual scales with the motion, resonance peaks, mode splits
in a rotating frame), read from :mod:`.features`. Frequencies in Hz, spin rates in rad/s.

Each sentence's numbers are also kept as data, by name (:data:`QUANTITIES`): the evidence of
a candidate is its text and a dictionary of these quantities (``Candidate.quantities``)."""
from __future__ import annotations

import numpy as np

from .candidates import COMPILED, PER_DOF
from .features import frf_peaks, spectral_peaks, spin_rates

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
    "error_before": "baseline mean NRMSE (-)",
    "error_after": "the candidate's mean NRMSE (-)",
}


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
def _centrifugal_sentence(q, d, ref, who, t, spin, steady, peaks, W):
    """Where the resonances sit against the reference at the top spin rate, and whether the
    gap grows with the spin rate (from earlier in the record); its numbers go into ``q``."""
    fd, fr = peaks(d[steady], t[steady]), peaks(ref[steady], t[steady])
    if not (fd and fr):
        return None
    gap = peak_gap(fd, fr)
    q.update(resonance_gap_percent=gap, spin_rate=W, measured_peaks_hz=list(map(float, fd)),
             reference_peaks_hz=list(map(float, fr)))
    sentence = (f"resonances sit {'high' if gap > 0 else 'low'}: {who} has "
                f"{hz(fr)}, the measurement {hz(fd)} ({gap:+.1f} %) at the spin rate "
                f"{W:.2f} rad/s")
    early = (spin > 0.05 * spin.max()) & (spin <= 0.7 * spin.max()) & ~steady
    if early.sum() >= len(t) // 10:
        ad, ar = peaks(d[early], t[early]), peaks(ref[early], t[early])
        if ad and ar:
            g0 = peak_gap(ad, ar)
            w0 = float(np.mean(spin[early]))
            grows = abs(gap) > abs(g0)
            q.update(early_resonance_gap_percent=g0, early_spin_rate=w0)
            sentence += (f"; {g0:+.1f} % at {w0:.2f} rad/s earlier in the record: the "
                         f"gap {'grows' if grows else 'does not grow'} with the spin "
                         "rate")
    return sentence


def _coriolis_sentence(q, d, ref, who, t, steady, peaks, W):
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
        return (f"mode pairs split in the rotating frame: the measurement has peaks at "
                f"{hz(fd)} where {who} has {hz(fr)}; split {gaps[k]:.3f} Hz, twice "
                f"the spin rate {2 * W / (2 * np.pi):.3f} Hz")
    if fd and fr:
        return f"no mode split beyond {who}'s: measured peaks {hz(fd)}, model {hz(fr)}"
    return None


def rotation_evidence(q, c, data, baseline, variants, base_p, channel, without):
    """Sentences on the resonances in a rotating frame: the measured spectrum against the
    model without the effect (the baseline, or for a pair the other effect's fitted single);
    their numbers go into ``q``."""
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
    parts = []
    if "centrifugal" in effects:
        parts.append(_centrifugal_sentence(q, d, *reference("centrifugal"), t, spin, steady,
                                           peaks, W))
    if "coriolis" in effects:
        parts.append(_coriolis_sentence(q, d, *reference("coriolis"), t, steady, peaks, W))
    return [p for p in parts if p is not None]


# ----------------------------------------------------------------------------------------
# the sentences of one candidate
# ----------------------------------------------------------------------------------------
def _frf_parts(q, effects, f, data, baseline):
    """Transfer functions: the resonance peak's height (damping) and position (gravity)."""
    parts = []
    ch = f["channel"]
    fd, fm = frf_peaks(data.channels[ch], data.x), frf_peaks(baseline.model[ch], data.x)
    if "viscous_damping" in effects and fd and fm:
        hd, hm = np.max(np.abs(data.channels[ch])), np.max(np.abs(baseline.model[ch]))
        q["peak_height_ratio"] = float(hd / hm)
        parts.append(f"the measured resonance peak is {hd / hm:.3g} x the model's height: "
                     f"{'more' if hd < hm else 'less'} damping")
    if "gravity" in effects and fd and fm:
        gap = peak_gap(fd, fm)   # > 0: the model's resonances sit above the measured ones
        q.update(resonance_offset_percent=gap, measured_peaks_hz=list(map(float, fd)),
                 reference_peaks_hz=list(map(float, fm)))
        parts.append(f"the model's resonances {hz(fm)} sit {gap:+.1f} % off the measured "
                     f"{hz(fd)}" + (": a restoring force the model lacks" if gap < 0 else ""))
    return parts


def _decay_parts(q, effects, f, decay_d, decay_m):
    """A free decay: how the measured and modelled oscillations decay (a damper)."""
    if "viscous_damping" not in effects or decay_d is None or decay_m is None:
        return []
    if decay_d < 1:
        q.update(decay_measured=float(decay_d), decay_model=float(decay_m))
        return [f"the measured oscillation decays to {decay_d:.2f} of its first peak, "
                f"the model's to {decay_m:.2f}; envelope {f.get('envelope', 'n/a')}"]
    return ["the measured oscillation does not decay"]


def _forced_parts(q, c, effects, f):
    """A forced response: how the residual scales with the response (a nonlinear force)."""
    expo_r = f.get("residual_exponent")
    if not (f.get("forced") and expo_r is not None and any(
            e in effects for e in ("cubic_stiffness", "coulomb_friction", "large_motion"))):
        return []
    q["residual_exponent"] = float(expo_r)
    after = ", after the refit" if c.refitted else ""
    if expo_r > 1.3:
        return [f"the residual grows faster than the response (exponent {expo_r:.2f} "
                f"against the window amplitude{after}): a force not proportional to "
                "the motion" + (", a stiffness that grows with amplitude"
                                if "cubic_stiffness" in effects else
                                " -- not the fixed-size force friction gives"
                                if effects == ["coulomb_friction"] else "")]
    if expo_r < 0.7:
        return [f"the residual is relatively largest where the response is small "
                f"(exponent {expo_r:.2f}{after}): a force of fixed size, as friction "
                "gives" + (" -- not a cubic spring, which grows with amplitude"
                           if effects == ["cubic_stiffness"] else "")]
    return [f"the residual scales with the response (exponent {expo_r:.2f}): "
            "no amplitude dependence seen"]


def _large_motion_sentence(q, expo, ratio, drift):
    """The amplitude signature of the nonlinear terms a linearised model drops."""
    bits = []
    if expo > 1.3:
        bits.append(f"error grows with amplitude (exponent {expo:.2f})")
        q["amplitude_exponent"] = float(expo)
    if ratio is not None:
        q["period_ratio"] = float(ratio)
        bits.append(f"the measured period is {ratio:.3f} x the model's" +
                    (" (it lengthens at large amplitude)" if ratio > 1.005 else
                     " (it shortens at large amplitude)" if ratio < 0.995 else ""))
    if drift is not None and abs(drift) > 0.005:
        q["period_drift"] = float(drift)
        bits.append(f"the measured period changes by {100 * drift:+.1f} % as the motion "
                    "decays")
    return " and ".join(bits) or "no amplitude signature in the residual"


def _period_parts(q, effects, f, ratio, drift):
    """The period: its drift with amplitude (cubic spring, large motion) and its ratio to the
    model's (large motion, gravity)."""
    parts = []
    if "cubic_stiffness" in effects and drift is not None:
        q["period_drift"] = float(drift)
        parts.append(f"oscillation period changes by {100 * drift:+.1f} % as the amplitude "
                     "decays" + (": the frequency depends on amplitude" if abs(drift) > 0.01
                                 else " (no amplitude dependence seen)"))
    if "large_motion" in effects:
        parts.append(_large_motion_sentence(q, f.get("amplitude_exponent", 0.0), ratio, drift))
    if "gravity" in effects and ratio is not None:
        q["period_ratio"] = float(ratio)
        parts.append(f"the measured period is {ratio:.3f} x the model's" +
                     (" at every amplitude" if drift is not None and abs(drift) < 0.01
                      else "") +
                     (": a missing restoring force" if ratio < 1 else ""))
    return parts


def evidence(c, f, e0, data=None, baseline=None, variants=None, base_p=None,
             without=None) -> tuple:
    """The evidence of candidate ``c`` from the features ``f`` (the baseline error ``e0`` to
    the candidate's last): (sentence, {quantity: value}), the numbers the sentence states by
    their names in :data:`QUANTITIES`; ``without(c, keep)``: the channels with only the
    effects ``keep`` of a candidate (the reference for a pair's rotation terms)."""
    q = {}
    decay_d, decay_m = f.get("decay_data"), f.get("decay_model")
    drift = f.get("period_drift")
    if f.get("forced"):   # a forced response has no free decay to read envelopes from
        decay_d = decay_m = drift = None
    effects = c.effect.split("+")
    if data is not None and data.kind == "frequency":
        parts = _frf_parts(q, effects, f, data, baseline)
    else:
        parts = _decay_parts(q, effects, f, decay_d, decay_m)
    if "coulomb_friction" in effects and (decay_d or 1) < 1:
        env = f.get("envelope", "n/a")
        parts.append(f"decay envelope is {env}" + (", not exponential" if env == "linear"
                                                   else ""))
    parts += _forced_parts(q, c, effects, f)
    parts += _period_parts(q, effects, f, f.get("period_ratio"), drift)
    if c.negligible:
        parts.append("its fitted value is negligible: the gain is not its own (it comes from "
                     "the refit)")
    if any(e in COMPILED for e in effects) and data is not None:
        parts += rotation_evidence(q, c, data, baseline, variants, base_p, f["channel"],
                                   without)
    q.update(error_before=float(e0), error_after=float(c.error))
    return "; ".join(parts + [f"error {e0:.3f} -> {c.error:.3f}"]), q


def with_location(c, located):
    """The candidate's evidence prefixed with where its per-coordinate effects were located
    (``located``: effect -> the screening's sentence)."""
    where = []
    for e in c.effect.split("+"):
        if e in located:
            at = [n[len(PER_DOF[e]):] for n in c.parameters if n.startswith(PER_DOF[e])]
            where.append(f"located at {', '.join(at)} ({located[e]})")
    return "; ".join(where + [c.evidence]) if where else c.evidence
