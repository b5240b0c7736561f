"""The search of one diagnosis: the baseline and the probe scales, the refit of the uncertain
parameters alone, every candidate fitted (a per-coordinate one first at the coordinates where
it tells), then pairs when no single candidate closes the gap; and the evidence sentences of
what was fitted. Errors are mean NRMSEs over the channels (dimensionless)."""
from __future__ import annotations

import time

import numpy as np

from ...inputs import SampledInputs
from ...progress import step
from ...simulation import integrate
from ..compare import compare
from .candidates import (
    COMPILED,
    COMPLIANT,
    LOCATED,
    NONLINEAR,
    PER_DOF,
    SMOOTHING_PREFIX,
    SMOOTHING_SHARE,
    Candidate,
    located_at,
)
from .coarse import content_frequency
from .compliant import fit_releases
from .evidence import evidence, with_location
from .features import features
from .fit import FAILURES, mean_error
from .identify import separating_channels
from .locate import MAX_LOCAL, probe_scale, screen_coordinates
from .refit import identifiable_parameters
from .sensors import is_sensor_parameter, model_parameters
from .sensors import probe_scale as sensor_scale
from .uncertainty import confounded_pairs
from .verdict import (
    classify,
    closes_gap,
    drop_negligible,
    is_negligible,
    needs_pairs,
    pair_order,
    rank_key,
    relative_shift,
)

MAX_SIMULATION_SECONDS = 2.0   # a candidate whose simulations cost more is left out by default
POLISH_RANGE = 2.0   # a coarse fit is polished when within this factor of the best error so far


# ----------------------------------------------------------------------------------------
# what is tried
# ----------------------------------------------------------------------------------------
def friction_smoothing(model, fitter) -> dict:
    """{vs_<coordinate>: speed}: the starting smoothing speed (m/s or rad/s) of each candidate
    Coulomb friction, SMOOTHING_SHARE of its coordinate's rms speed in the baseline's motion (a
    fixed speed was too sharp for a slow joint and too smooth for a fast one); a friction fit
    fits it with the level."""
    names = [n for n in model.parameters if n.startswith(SMOOTHING_PREFIX) and
             n[len(SMOOTHING_PREFIX):] in model.coordinates]
    if not names or fitter.motion is None:
        return {}
    t = fitter.kind.data.x
    out = {}
    for n in names:
        q = fitter.motion[:, model.coordinates.index(n[len(SMOOTHING_PREFIX):])]
        rms = float(np.sqrt(np.mean(np.gradient(q, t) ** 2))) if len(q) > 2 else 0.0
        out[n] = SMOOTHING_SHARE * rms if rms > 0 else model.parameters[n]
    return out


def identifiable_candidates(cands, data, notes):
    """A transfer function is a property of the linearised model: on frequency-domain data the
    effects without a linear part cannot show, and leave (with a note)."""
    if data.kind != "frequency":
        return cands
    dropped = [c for c in cands if c in NONLINEAR]
    if dropped:
        notes.append(f"{', '.join(dropped)}: not identifiable from frequency-domain data "
                     "(a transfer function is the linearised model's)")
    return [c for c in cands if c not in NONLINEAR]


def first_builds(cands, pairs):
    """The builds to start at once: the base first, then each rotation variant -- with both
    rotation terms missing also their pair (they come together in a rotating frame)."""
    rot = [c for c in cands if c in COMPILED]
    return [()] + [(c,) for c in rot] + ([tuple(rot)] if pairs and len(rot) == 2 else [])


def nonlinear_cost(model, data, params, x0):
    """Seconds one simulation of the record with the nonlinear equations takes, from a
    twentieth of it (at least 20 samples)."""
    k = min(len(data.x), max(20, len(data.x) // 20))
    t = data.x[:k]
    inputs = SampledInputs(t, {n: v[:k] for n, v in data.inputs.items()}) if data.inputs \
        else None
    t0 = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            integrate(model, t, x0, model.param_vector(model_parameters(params)), inputs,
                      linear=False)
    except FAILURES:
        return 0.0   # it fails fast: the fit will say so
    return (time.perf_counter() - t0) * len(data.x) / k


def channel_errors(sim, data):
    """NRMSE rms(model - data) / rms(data) per channel."""
    return {c: float(np.sqrt(np.mean(np.abs(sim[c] - d) ** 2)) /
                     max(np.sqrt(np.mean(np.abs(d) ** 2)), 1e-300))
            for c, d in data.channels.items()}


# ----------------------------------------------------------------------------------------
# the fits
# ----------------------------------------------------------------------------------------
class Search:
    """The fits of one diagnosis on the superset ``model`` (its builds: ``variants``):
    ``new_params`` (effect -> its new parameters, at zero in ``base_p``), the ``uncertain``
    parameters refitted with each (None: those of ``physical`` the data identify, see
    :func:`identifiable_parameters`, with ``noise`` the data's level), small-motion kinematics
    when ``linear_base``. Computes the baseline comparison and the probe scales; ``left_out``
    names the physical parameters not refitted, and why."""

    def __init__(self, model, data, fitter, variants, new_params, uncertain, linear_base,
                 physical=None, noise=0.0):
        self.model, self.data, self.fitter, self.variants = model, data, fitter, variants
        self.new_params, self.linear_base = new_params, linear_base
        self.frequency = data.kind == "frequency"
        p0 = {k: 0.0 for eff in new_params.values() for k in eff}
        self.baseline = compare(model, data, params=model_parameters(p0), linear=linear_base,
                                x0=fitter.x0_given, fit_x0=fitter.fit_x0)
        fitter.start(model, p0, linear_base)
        self.left_out = {}
        if uncertain is None:
            physical = physical or {}
            own = {k: model.parameters[k] for k in physical}
            uncertain, self.left_out = identifiable_parameters(
                fitter, model, {**own, **p0}, linear_base, dict(physical), noise, fitter.pool)
        self.uncertain = uncertain
        self.logs = set(uncertain)
        self.smoothing = friction_smoothing(model, fitter)   # set from the data, not fitted
        self.base_p = {**{k: model.parameters[k] for k in uncertain}, **p0, **self.smoothing}
        self.e0 = self.baseline.error
        lin0 = model.linearize(p=model_parameters(self.base_p))
        top = content_frequency(data) if data.kind == "time" else 0.0
        self.scales = {n: sensor_scale(n, data, top) if is_sensor_parameter(n) else
                       probe_scale(n, model, data, fitter.motion, lin0)
                       for eff in new_params.values() for n in eff}
        self.active = {e: list(v) for e, v in new_params.items()}   # the parameters each fits
        self.located = {}                                            # effect -> where
        self.refit, self.refit_residual = {}, None
        self.refit_per_channel, self.refit_model = {}, None
        self.ref_p, self.ref_x = dict(self.base_p), None   # where per-DOF effects are screened
        self.floor = 0.0   # the error the noise allows (set by run)
        self.releases = []  # (body, primitive) a compliant joint may release (.compliant)
        self.defer_speeds = False   # a single friction's speeds wait for the other singles
        self.best_error = np.inf    # the lowest whole-record error of a candidate so far

    def affordable(self, cands, requested, notes) -> list:
        """The candidates without large_motion when its nonlinear equations are too slow: for
        a large, stiff model they can cost seconds a simulation and a fit needs hundreds --
        estimated from a short stretch (with a note), unless the candidates were ``requested``
        by name (or the data are frequency-domain: it is not a candidate there)."""
        if "large_motion" not in cands or requested is not None or self.frequency:
            return cands
        cost = nonlinear_cost(self.model, self.data, self.base_p, self.fitter.x_start)
        if cost <= MAX_SIMULATION_SECONDS:
            return cands
        notes.append(f"large_motion: not tried -- one simulation with the nonlinear "
                     f"equations takes about {cost:.0f} s here ({self.model.n} DOF) and a "
                     "fit needs hundreds; name it in the candidates to try it anyway")
        return [c for c in cands if c != "large_motion"]

    def fit(self, effects) -> Candidate:
        """Fit the effects together (their active parameters and the uncertain ones); a
        friction that gains then has its smoothing speeds fitted too (:meth:`_fit_speeds`).
        The fit starts from the model's values of the uncertain parameters; a parametric
        candidate (which holds the refit at zero) whose fit ends above the refit is reported at
        that zero, never as a loss (a rotation term is a structural change, not nested)."""
        cand = self._fit(list(effects))
        if not (self.defer_speeds and list(effects) == ["coulomb_friction"]):
            cand = self._fit_speeds(cand, list(effects))
        nested = not any(e in COMPILED for e in effects)   # a rotation term is structural
        if self.refit and nested and not cand.no_effect and cand.error > self.null()["error"]:
            # the refit is the candidate with its own parameters at zero: a fit from the
            # model's values that ends above it sat in a worse minimum (a friction fit on a
            # shaker chain ended at 0.67 against the refit's 0.63, a negative likelihood
            # ratio), and the best point known of it is that zero (fitting it again from the
            # refit's values doubled the simulations of the 15,000-sample shaker row)
            return self._at_null(effects, negligible=True)
        return cand

    def _at_null(self, effects, negligible=False, no_effect=False) -> Candidate:
        """The candidate at its own parameters' zero: the refit (its error, channels, values)."""
        null = self.null()
        own = [n for e in effects for n in self.active.get(e, [])]
        return Candidate("+".join(effects), null["error"], self.e0 / max(null["error"], 1e-300),
                         {k: 0.0 for k in own}, "", dict(null["per_channel"]),
                         dict(self.refit.get("parameters", {})), null["shift"], negligible,
                         x0=self.ref_x, model=null["model"], no_effect=no_effect)

    def _fit_speeds(self, cand, effects):
        """A friction's smoothing speeds (vs_<coordinate>, log scale) fitted with its levels,
        from the fit with the data's speeds -- only when that fit gains a tenth over the null
        and has not reached the noise level
        (a friction that explains nothing is not worth six more columns: a 3-DOF shaker's
        useless friction cost 700 of 885 simulations when they were always fitted)."""
        fc = PER_DOF["coulomb_friction"]
        speeds = [f"{SMOOTHING_PREFIX}{n[len(fc):]}" for n in cand.parameters
                  if n.startswith(fc) and cand.parameters[n] > 0]
        speeds = [v for v in speeds if v in self.smoothing]
        if "coulomb_friction" not in effects or not speeds or cand.no_effect or \
                not cand.error < 0.9 * self.null()["error"] or cand.error <= self.floor:
            # (at the noise level already: six more columns cannot tell more)
            return cand
        start = {**self.base_p, **cand.parameters, **cand.refitted}
        levels = [n for n in cand.parameters if n.startswith(fc) and cand.parameters[n] > 0]
        second = self._fit(effects, speeds=speeds, start=start, logs=set(levels))
        return second if second.error < cand.error else cand

    def _fit(self, effects, speeds=(), start=None, logs=()) -> Candidate:
        active, uncertain = self.active, self.uncertain
        speeds = list(speeds)
        names = [n for e in effects for n in active.get(e, [])] + speeds + uncertain
        # friction and cubic springs keep small-motion kinematics (the laws are simulated in
        # full either way); only large_motion asks for the nonlinear equations
        linear = self.linear_base and "large_motion" not in effects
        m = self.variants.get(tuple(e for e in effects if e in COMPILED))
        own = [n for e_ in effects for n in active.get(e_, [])] + speeds
        # polished on the whole record only if it beats the null and could rank first: a
        # coarse optimum at twice the best error so far will not become the verdict in a few
        # full-rate steps (a friction beside the viscous damping that explains a free decay:
        # its polish was a fifth of the diagnosis's CPU time)
        below = min(self.null()["error"], POLISH_RANGE * self.best_error)
        fitted = self.fitter.run(m, names, start or self.base_p, linear,
                                 self.logs | set(speeds) | set(logs), self.scales,
                                 polish_below=below)
        if fitted is None:
            # its parameters change no channel (gravity along a slider's free axis measured
            # by accelerometers): what it would fit is the refit, so it is not fitted again
            return self._at_null(effects, no_effect=True)
        p, r, sim, x0, sure = fitted
        e = mean_error(r, self.data)
        self.best_error = min(self.best_error, e)
        cand = Candidate("+".join(effects), e, self.e0 / max(e, 1e-300), {k: p[k] for k in own},
                         "", channel_errors(sim, self.data), {k: p[k] for k in uncertain},
                         relative_shift(p, self.base_p, uncertain),
                         is_negligible(effects, p, active, self.scales), x0=x0, model=sim,
                         uncertainty=sure)
        return cand

    def null(self) -> dict:
        """The null hypothesis every candidate is judged against: the refit of the uncertain
        parameters (without any, the model as given): error, per-channel errors, shift and
        channel samples."""
        if self.refit:
            return {"error": self.refit["error"], "per_channel": self.refit_per_channel,
                    "shift": self.refit["shift"], "model": self.refit_model}
        return {"error": self.e0, "shift": 0.0, "model": self.baseline.model,
                "per_channel": {c: v["error"] for c, v in self.baseline.per_channel.items()}}

    def refit_uncertain(self):
        """The uncertain parameters alone (``refit``), where the per-coordinate effects are
        then screened."""
        if not self.uncertain:
            return
        p_r, r_r, sim_r, x_r, sure = self.fitter.run(self.model, self.uncertain, self.base_p,
                                                     self.linear_base, self.logs, self.scales)
        self.refit = {"error": mean_error(r_r, self.data),
                      "parameters": {k: p_r[k] for k in self.uncertain},
                      "shift": relative_shift(p_r, self.base_p, self.uncertain),
                      "uncertainty": sure.to_dict()}
        self.refit_per_channel = channel_errors(sim_r, self.data)
        self.refit_model = sim_r
        self.ref_p, self.ref_x, self.refit_residual = dict(p_r), x_r, r_r

    def fit_located(self, eff, floor) -> Candidate:
        """Where does a per-coordinate effect act? First-order gains of each coordinate's
        parameter, then a fit at the telling ones; at every coordinate too when the telling
        ones fall short -- unless the effect explains next to nothing anywhere."""
        every = list(self.new_params.get(eff, {}))
        self.active[eff], self.located[eff], top = screen_coordinates(
            self.fitter, self.model, every, self.ref_p, self.ref_x, self.linear_base,
            self.scales, self.uncertain, self.fitter.pool)
        cand = self.fit([eff])
        # the score test is first order: far from the data (an undamped model of a decaying
        # record) it can see no share anywhere while the fit at its pick still gains -- then
        # every coordinate is tried as well; not when the fit at the pick gained nothing
        null = self.null()["error"]
        tells = (top > 0.02 and cand.error < null) or cand.error < 0.9 * null
        if cand.error > floor and tells and \
                len(self.active[eff]) < len(every) <= 4 * MAX_LOCAL:
            subset = self.active[eff]
            self.active[eff] = every
            full = self.fit([eff])
            if rank_key(full, floor) < rank_key(cand, floor):
                cand = full
            else:
                self.active[eff] = subset
        drop_negligible(cand, eff, self.scales)
        return cand

    def fit_gains(self, floor) -> Candidate:
        """A calibration error: the channels fix their gains relative to each other only (a
        gain common to every channel is a change of the model's scale, or of a free
        response's initial amplitude), so a gain is fitted at one channel at a time, the
        others read as true -- at the telling channels of the score test, the best fit ranking
        (the one that keeps the model's own values first); when none of them reaches the noise
        level, at those channels together (at most all but one)."""
        eff = "sensor_gain"
        every = list(self.new_params[eff])
        keep, self.located[eff], _ = screen_coordinates(
            self.fitter, self.model, every, self.ref_p, self.ref_x, self.linear_base,
            self.scales, self.uncertain, self.fitter.pool)
        options = [[n] for n in keep]
        if len(every) > 2:
            options.append(keep if len(keep) < len(every) else keep[:-1])
        best, fits = None, []
        for k, names in enumerate(options):
            if k == len(keep) and (best.error <= floor or len(names) < 2):
                break
            self.active[eff] = names
            cand = self.fit([eff])
            fits.append(cand)
            if best is None or rank_key(cand, floor) < rank_key(best, floor):
                best, chosen = cand, names
        self.active[eff] = chosen
        also = [c for c in fits if c is not best and c.error <= floor and not c.negligible]
        if also:   # the data fix the ratio of the gains: say which other reading fits
            self.located[eff] += "; " + "; ".join(
                f"a gain at {located_at(n)} fits as well ({c.parameters[n]:+.4g}) with the "
                f"model's parameters moved by up to {100 * c.shift:.1f} %: the channels fix "
                "only the ratio of their gains" for c in also for n in c.parameters)
        drop_negligible(best, eff, self.scales)
        return best

    def fit_singles(self, cands, floor) -> list:
        """Every candidate alone, ranked best first (the rotation variants last: their builds
        overlap the other fits)."""
        results = []
        order = sorted(cands, key=lambda e: e in COMPILED)
        for k, eff in enumerate(order):
            step(k + 1, len(order), f"fitting candidate {eff}")
            if eff == COMPLIANT:
                cand = fit_releases(self, self.releases, self.variants.folder,
                                    f"{self.variants.name}_released", floor)
                if cand is not None:
                    results.append(cand)
            elif eff == "sensor_gain" and len(self.new_params[eff]) > 1:   # time or FRF
                results.append(self.fit_gains(floor))
            elif eff in LOCATED and len(self.new_params.get(eff, {})) > 1 and \
                    not self.frequency:
                results.append(self.fit_located(eff, floor))
            else:
                results.append(self.fit([eff]))
        return sorted(results, key=lambda c: rank_key(c, floor))

    def speeds_after(self, singles, floor, notes) -> list:
        """A single friction's smoothing speeds (:meth:`_fit_speeds`), fitted once the other
        singles are known, unless one of them closes the gap with fewer parameters of its own
        than the friction would have with its speeds: the friction could then not rank above
        it (:func:`.verdict.rank_key`), and six more columns of whole fits would buy nothing
        (the free 5-DOF rig at 250,000 samples, its dampers hidden: the speeds' fit cost a
        fifth of the diagnosis)."""
        eff = "coulomb_friction"
        out = []
        for c in singles:
            if c.effect == eff:
                with_speeds = 2 * len(c.parameters)
                better = [o for o in singles if o is not c and closes_gap(o, floor) and
                          len(o.parameters) < with_speeds]
                if better:
                    notes.append(f"{eff}: its smoothing speeds were not fitted -- "
                                 f"{better[0].effect} closes the gap with fewer parameters")
                else:
                    c = self._fit_speeds(c, [eff])
                    drop_negligible(c, eff, self.scales)
            out.append(c)
        return sorted(out, key=lambda c: rank_key(c, floor))

    def fit_pairs(self, results, floor, notes) -> list:
        """Pairs in :func:`pair_order`, stopping at one that closes the gap; all ranked."""
        combos = pair_order([c.effect for c in results])
        self.variants.prepare([tuple(e for e in c if e in COMPILED) for c in combos[:2]])
        results = list(results)
        for k, combo in enumerate(combos):
            step(k + 1, len(combos), f"fitting the pair {' + '.join(combo)}")
            cand = self.fit(combo)
            results.append(cand)
            if closes_gap(cand, floor):
                notes.append(f"pairs: stopped after {k + 1} of {len(combos)}, {cand.effect} "
                             "closes the gap")
                break
        return sorted(results, key=lambda c: rank_key(c, floor))

    def classify(self, results, floor, sigma):
        """(supported ranked best first, not supported): see :func:`.verdict.classify`."""
        n = len(next(iter(self.data.channels.values())))
        supported, rejected = classify(results, self.null(), sigma, n, floor)
        return sorted(supported, key=lambda c: rank_key(c, floor)), rejected

    def run(self, cands, floor, pairs, notes, sigma, reserve=()) -> tuple:
        """The refit, the singles and (``pairs``, when needed) the pairs, judged against the
        refit with the noise level ``sigma``: (supported candidates ranked best first, those
        the data do not support, whether pairs were tried). The ``reserve`` candidates (the
        sensor faults, unless named) are fitted only when no single of ``cands`` closes the
        gap: the model's physics is suspected first."""
        self.floor = floor
        self.refit_uncertain()
        self.defer_speeds = True
        singles = self.fit_singles(cands, floor)
        if reserve and not any(closes_gap(c, floor) for c in singles):
            if cands:
                notes.append(f"none of {', '.join(cands)} closes the gap alone: "
                             f"{', '.join(reserve)} were tried as well")
            singles = sorted(singles + self.fit_singles(reserve, floor),
                             key=lambda c: rank_key(c, floor))
        self.defer_speeds = False
        singles = self.speeds_after(singles, floor, notes)
        supported, rejected = self.classify(singles, floor, sigma)
        # a pair's second effect may do nothing alone (centrifugal without Coriolis terms):
        # every single that changes the channels pairs, the supported ones first
        singles = supported + [c for c in rejected if not c.no_effect]
        if pairs and needs_pairs(singles, self.refit, floor):
            # a release is its own structure: it pairs with nothing
            singles = [c for c in singles if c.effect != COMPLIANT]
            pairs_only = [c for c in self.fit_pairs(singles, floor, notes)
                          if "+" in c.effect]
            more, less = self.classify(pairs_only, floor, sigma)
            ranked = sorted(supported + more, key=lambda c: rank_key(c, floor))
            return ranked, rejected + less, True
        return supported, rejected, False

    def without(self, cand, keep):
        """The channels of the model with only the effects ``keep`` of a candidate, at the
        model's own values of the uncertain parameters (what the missing one must explain)."""
        params = dict(self.base_p)
        params.update({k: v for k, v in cand.parameters.items()
                       if any(k in self.new_params.get(e, {}) for e in keep)})
        linear = self.linear_base and "large_motion" not in keep
        try:
            m = self.variants.get(tuple(e for e in keep if e in COMPILED))
            return self.fitter.residual(m, params, linear, cand.x0, whole=True)[1]
        except FAILURES:
            return None

    def suggest_channels(self, results):
        """For the verdict's fit (the best supported candidate, and the refit) the unmeasured
        channel that would tell apart each pair of its parameters the measured channels
        cannot (:func:`.identify.separating_channels`; time records)."""
        if self.frequency:
            return
        for c in results[:1]:
            sure = c.uncertainty
            if sure is None or not sure.pairs():
                continue
            keep = tuple(e for e in c.effect.split("+") if e in COMPILED)
            linear = self.linear_base and "large_motion" not in c.effect.split("+")
            params = model_parameters({**self.base_p, **c.parameters, **c.refitted})
            # an unmeasured channel has no sensor fault to tell apart
            pairs = [p for p in sure.pairs() if not any(map(is_sensor_parameter, p))]
            sure.separating = separating_channels(self.variants.get(keep), self.data, params,
                                                  linear, c.x0, pairs)
        sure = self.refit.get("uncertainty") if self.refit else None
        if sure:
            pairs = confounded_pairs(sure["correlated"], sure["unidentifiable"])
            if pairs:
                sure["separating"] = separating_channels(self.model, self.data,
                                                         model_parameters(self.ref_p),
                                                         self.linear_base, self.ref_x, pairs)

    def fault_free(self, c):
        """What a sensor fault is read against: the candidate's own fit with its sensor
        parameters at zero -- the model it found, as true sensors would read it (the refit,
        without the fault, had taken up part of a delay into the damping); the refit's channels
        for any other candidate."""
        own = model_parameters(c.parameters)
        if len(own) == len(c.parameters):
            return self.null()["model"]
        effects = [e for e in c.effect.split("+") if e in COMPILED]
        linear = self.linear_base and "large_motion" not in c.effect.split("+")
        try:
            return self.fitter.residual(self.variants.get(tuple(effects)),
                                        {**self.base_p, **own, **c.refitted}, linear, c.x0,
                                        whole=True)[1]
        except FAILURES:
            return self.null()["model"]

    def describe(self, results):
        """Each candidate's evidence sentence (and where its per-coordinate effects act)."""
        f = features(self.data, self.baseline, self.refit_residual)
        vectors = None
        if any("sensor_misalignment" in c.effect.split("+") for c in results):
            try:   # the refit's accelerometer components: what a tilt is read against
                vectors = self.fitter.full.vectors(self.model, self.ref_p, self.linear_base,
                                                   self.ref_x)
            except FAILURES:
                vectors = None
        for c in results:
            c.evidence, c.items, c.quantities = evidence(
                c, f, self.e0, data=self.data, baseline=self.baseline, variants=self.variants,
                base_p=model_parameters(self.base_p), without=self.without,
                reference=self.fault_free(c), vectors=vectors,
                groups=self.fitter.full.groups)
            c.evidence = with_location(c, self.located)
