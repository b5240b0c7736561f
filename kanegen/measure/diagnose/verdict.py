"""Judging the fits: the ranking of candidates (parsimony first), fitted parameters that count
as zero, when and which pairs to try, and the verdict sentence. Errors are mean NRMSEs
(dimensionless); ``floor`` is the error the noise allows."""
from __future__ import annotations

import itertools

from .candidates import LOCATED

REFIT_SHIFT = 0.01
NEGLIGIBLE = 2e-3     # a fitted parameter below this fraction of its probe scale counts as zero
SIGNIFICANCE = 1e-3   # false-alarm probability of the likelihood-ratio test against the refit


def residual_sum(per_channel, samples) -> float:
    """The sum of squares of a fit's stacked residual (each channel scaled by its data rms)
    from its per-channel NRMSEs: samples x sum of their squares."""
    return float(samples * sum(e ** 2 for e in per_channel.values()))


def likelihood_ratio_threshold(extra) -> float:
    """The chi-square quantile a gain over the refit must pass with ``extra`` parameters."""
    from scipy.stats import chi2
    return float(chi2.isf(SIGNIFICANCE, max(1, extra)))


def classify(results, null, sigma, samples, floor):
    """Which fits the data support, beside the refit of the uncertain parameters (the null
    hypothesis, ``null``: its per-channel errors and shift; the baseline without uncertain
    parameters). Every candidate is fitted on top of the refit, so extra parameters can only
    lower the error: a candidate counts only if its gain is significant -- the likelihood
    ratio (RSS_refit - RSS) / sigma^2 (sigma: the estimated noise level, the residual's
    standard deviation when the model is right) above the chi-square quantile of its number
    of extra parameters at SIGNIFICANCE (a parameter-free structural change, large motion or
    a rotation term, counts as one). It is also supported when it reaches the noise level
    with the model's own values where the refit must move them (at one spin rate a centrifugal
    term and a softer spring fit alike; the verdict says so). Sets ``likelihood_ratio``,
    ``extra_parameters`` and ``reason`` (why not supported: no effect on the channels, own
    parameters fitted to ~0, gain not significant) on each; returns (supported, not
    supported), each in the order given."""
    rss0 = residual_sum(null["per_channel"], samples)
    var = max(sigma, 1e-4) ** 2
    supported, rejected = [], []
    for c in results:
        c.extra_parameters = max(1, len(c.parameters)) if not c.no_effect else len(c.parameters)
        c.likelihood_ratio = (rss0 - residual_sum(c.per_channel, samples)) / var
        need = likelihood_ratio_threshold(c.extra_parameters)
        keeps_own = (c.error <= floor and c.shift <= REFIT_SHIFT < null.get("shift", 0.0)
                     and not c.negligible)
        if c.no_effect:
            c.reason = (f"no effect on the measured channels: {', '.join(c.parameters) or 'it'}"
                        " changes none of them (left at 0)")
        elif c.negligible:
            c.reason = "its own parameters fitted to about zero: it explains nothing itself"
        elif c.likelihood_ratio < 0 and not keeps_own:
            # a structural change (a rotation term) is not nested in the refit: it can fit worse
            c.reason = (f"fits worse than the refit: error {c.error:.4g} against "
                        f"{null['error']:.4g} (likelihood ratio {c.likelihood_ratio:.3g})")
        elif c.likelihood_ratio <= need and not keeps_own:
            c.reason = (f"gain over the refit not significant: likelihood ratio "
                        f"{c.likelihood_ratio:.3g} <= {need:.3g} (chi-square, "
                        f"{c.extra_parameters} extra parameter"
                        f"{'s' if c.extra_parameters > 1 else ''}, p = {SIGNIFICANCE:g})")
        else:
            c.reason = ""
        (rejected if c.reason else supported).append(c)
    return supported, rejected


def relative_shift(p, base_p, uncertain):
    """The largest relative change of an uncertain parameter from the model's own value."""
    return max([abs(p[k] / base_p[k] - 1) for k in uncertain if base_p[k]] or [0.0])


def is_negligible(effects, params, active, scales):
    """Whether a parametric effect of ``effects`` was fitted to ~0 (all its parameters in
    ``active`` below NEGLIGIBLE of their probe scale): it explains nothing itself (what it
    gains comes from the refit)."""
    return any(active.get(e) and all(abs(params[n]) < NEGLIGIBLE * scales[n]
                                     for n in active[e])
               for e in effects)


def drop_negligible(cand, effect, scales):
    """A per-coordinate effect's parameters fitted to ~0 (below NEGLIGIBLE of their probe
    scale) explain nothing: they leave the candidate (its largest one always stays), so the
    reported and applied effect sits only where it acts."""
    own = [n for n in cand.parameters if n.startswith(LOCATED[effect])]
    if len(own) < 2:
        return
    big = max(own, key=lambda n: abs(cand.parameters[n]) / scales[n])
    for n in own:
        if n != big and abs(cand.parameters[n]) < NEGLIGIBLE * scales[n]:
            del cand.parameters[n]


def rank_key(c, floor):
    """Sort key: candidates at the noise level first, among them those that keep the model's
    own parameter values, then those with fewer fitted parameters of their own (a pendulum's
    large motion needs none; a softening cubic spring, its leading term, needs one), then by
    error."""
    within = c.error <= floor
    return (not within, within and c.shift > REFIT_SHIFT, c.negligible,
            len(c.parameters) if within else 0, c.error)


def needs_pairs(results, refit, floor):
    """Whether to try pairs: the best single (``results`` ranked) does not reach the noise
    level, or reaches it only by moving an uncertain parameter while a refit alone does not."""
    best = results[0] if results else None
    refit_closes = bool(refit) and refit["error"] <= floor
    return bool(best) and len(results) >= 2 and (best.error > floor or (
        best.shift > REFIT_SHIFT and not refit_closes))


def pair_order(ranked):
    """The pairs to try, from the effects ranked best first: the best single with every other
    candidate -- its physical partner first (the second effect of a pair may do nothing alone:
    centrifugal without Coriolis terms) -- then the next best among themselves."""
    partner = {"centrifugal": "coriolis", "coriolis": "centrifugal"}
    others = sorted(ranked[1:], key=lambda e: e != partner.get(ranked[0]))
    combos = [(ranked[0], e) for e in others]
    combos += [c for c in itertools.combinations(ranked[1:3], 2) if c not in combos]
    return combos


def closes_gap(cand, floor):
    """A fit that reaches the noise level with the model's own values (and is not one whose
    own parameters fitted to ~0)."""
    return not cand.negligible and cand.error <= floor and cand.shift <= REFIT_SHIFT


def _refit_suffices(refit, best, floor):
    """The uncertain parameters alone reach the noise level, about as well as the best
    candidate, which does not keep the model's own values where the refit moves them."""
    return bool(refit) and refit["error"] <= floor and not (
        best and best.error <= floor and best.shift <= REFIT_SHIFT < refit["shift"]) and \
        (not best or refit["error"] <= 1.2 * best.error)


def _missing_effect(best, results, refit, base_p, floor):
    """The verdict sentence for a candidate (or pair) that explains the gap."""
    verdict = f"missing effect: {best.effect}"
    if "+" in best.effect:
        singles = [c for c in results if "+" not in c.effect]
        why = ("no single candidate closes the gap" if all(c.error > floor for c in singles)
               else "no single candidate closes the gap with the model's own parameter "
                    "values")
        verdict += f" (a pair: {why}; pairs were tried)"
    if refit and refit["error"] <= floor:
        moved = ", ".join(f"{k} {100 * (v / base_p[k] - 1):+.1f} %"
                          for k, v in refit["parameters"].items() if base_p[k])
        verdict += (f"; a refit alone ({moved}) fits as well: the data cannot tell them "
                    "apart, the effect keeps the model's own values")
    return verdict


# a supported candidate that leaves more than the noise but takes the error below this share
# of the baseline's is named in an unexplained verdict as explaining part of the gap
PART_OF_THE_GAP = 0.34


def judge(e0, floor, refit, results, base_p, tried_pairs):
    """(verdict sentence, adequate) from the baseline error ``e0``, the refit of the uncertain
    parameters alone (``refit``, {} if none) and the candidates ranked best first."""
    best = results[0] if results else None
    if e0 <= floor:
        return "adequate: the error is at the noise level", True
    if _refit_suffices(refit, best, floor):
        return "refit: parameters are off, no effect is missing", False
    if best and best.error <= floor:
        return _missing_effect(best, results, refit, base_p, floor), False
    tried = "candidate" + (" or pair" if tried_pairs else "")
    if best and best.error <= PART_OF_THE_GAP * e0:
        # never said to close a gap it leaves open: the effect is part of the story only
        return (f"unexplained: no {tried} brings the error to the noise level; "
                f"{best.effect} explains part of it (error {e0:.4g} -> {best.error:.4g}, the "
                f"noise allows {floor:.4g}): something outside the candidates is missing as "
                "well"), False
    return f"unexplained: no {tried} brings the error near the noise level", False
