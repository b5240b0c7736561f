"""The search of one diagnosis: the baseline and the probe scales, the refit of the uncertain
parameters alone, every candidate fitted (a per-coordinate one first at the coordinates where
it tells), then pairs when no single candidate closes the gap; and the evidence sentences of
what was fitted. Errors are mean NRMSEs over the channels (dimensionless)."""
from __future__ import annotations

import copy
import time

import numpy as np
import sympy as sp

from ...errors import InputError, did_you_mean
from ...inputs import SampledInputs
from ...model.reader import model_from_dict
from ...progress import step
from ...simulation import integrate
from ..compare import compare
from .candidates import COMPILED, NONLINEAR, PER_DOF, Candidate
from .evidence import evidence, with_location
from .features import features
from .fit import FAILURES, mean_error
from .locate import MAX_LOCAL, probe_scale, screen_coordinates
from .verdict import (
    closes_gap,
    drop_negligible,
    is_negligible,
    needs_pairs,
    pair_order,
    rank_key,
    relative_shift,
)

MAX_SIMULATION_SECONDS = 2.0   # a candidate whose simulations cost more is left out by default


# ----------------------------------------------------------------------------------------
# what is tried
# ----------------------------------------------------------------------------------------
def default_uncertain(model, data_dict):
    """Parameters of joint springs and dampers of the original model (the usual suspects)."""
    desc = model_from_dict(copy.deepcopy(data_dict))
    names = set()
    for b in desc.bodies:
        for d in b.dofs:
            for e in (d.stiffness, d.damping):
                names |= {str(s) for s in sp.sympify(e).free_symbols}
    return [p for p in model.parameters if p in names and model.parameters[p] != 0]


def uncertain_parameters(model, original, uncertain, model_file):
    """The parameters refitted with every candidate: ``uncertain``, checked, or by default
    those of the joint springs and dampers."""
    uncertain = default_uncertain(model, original) if uncertain is None else list(uncertain)
    for u in uncertain:
        if u not in model.parameters:
            raise InputError(f"uncertain parameter '{u}' is not a parameter of "
                             f"{model_file}{did_you_mean(u, model.parameters)}")
    return uncertain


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
            integrate(model, t, x0, model.param_vector(params), inputs, linear=False)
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
    parameters refitted with each, small-motion kinematics when ``linear_base``. Computes the
    baseline comparison and the probe scales."""

    def __init__(self, model, data, fitter, variants, new_params, uncertain, linear_base):
        self.model, self.data, self.fitter, self.variants = model, data, fitter, variants
        self.new_params, self.uncertain, self.linear_base = new_params, uncertain, linear_base
        self.frequency = data.kind == "frequency"
        self.logs = set(uncertain)
        p0 = {k: 0.0 for eff in new_params.values() for k in eff}
        self.base_p = {**{k: model.parameters[k] for k in uncertain}, **p0}
        self.baseline = compare(model, data, params=self.base_p, linear=linear_base)
        fitter.start(model, self.base_p, linear_base)
        self.e0 = self.baseline.error
        lin0 = model.linearize(p=self.base_p)
        self.scales = {n: probe_scale(n, model, data, fitter.motion, lin0)
                       for eff in new_params.values() for n in eff}
        self.active = {e: list(v) for e, v in new_params.items()}   # the parameters each fits
        self.located = {}                                            # effect -> where
        self.refit, self.refit_residual = {}, None
        self.ref_p, self.ref_x = dict(self.base_p), None   # where per-DOF effects are screened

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
        """Fit the effects together (their active parameters and the uncertain ones)."""
        effects = list(effects)
        active, uncertain = self.active, self.uncertain
        names = [n for e in effects for n in active.get(e, [])] + uncertain
        # friction and cubic springs keep small-motion kinematics (the laws are simulated in
        # full either way); only large_motion asks for the nonlinear equations
        linear = self.linear_base and "large_motion" not in effects
        m = self.variants.get(tuple(e for e in effects if e in COMPILED))
        p, r, sim, x0 = self.fitter.run(m, names, self.base_p, linear, self.logs, self.scales)
        e = mean_error(r, self.data)
        own = [n for e_ in effects for n in active.get(e_, [])]
        return Candidate("+".join(effects), e, self.e0 / max(e, 1e-300), {k: p[k] for k in own},
                         "", channel_errors(sim, self.data), {k: p[k] for k in uncertain},
                         relative_shift(p, self.base_p, uncertain),
                         is_negligible(effects, p, active, self.scales), x0=x0, model=sim)

    def refit_uncertain(self):
        """The uncertain parameters alone (``refit``), where the per-coordinate effects are
        then screened."""
        if not self.uncertain:
            return
        p_r, r_r, _, x_r = self.fitter.run(self.model, self.uncertain, self.base_p,
                                           self.linear_base, self.logs, self.scales)
        self.refit = {"error": mean_error(r_r, self.data),
                      "parameters": {k: p_r[k] for k in self.uncertain},
                      "shift": relative_shift(p_r, self.base_p, self.uncertain)}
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
        if cand.error > floor and top > 0.02 and \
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

    def fit_singles(self, cands, floor) -> list:
        """Every candidate alone, ranked best first (the rotation variants last: their builds
        overlap the other fits)."""
        results = []
        order = sorted(cands, key=lambda e: e in COMPILED)
        for k, eff in enumerate(order):
            step(k + 1, len(order), f"fitting candidate {eff}")
            if eff in PER_DOF and len(self.new_params.get(eff, {})) > 1 and not self.frequency:
                results.append(self.fit_located(eff, floor))
            else:
                results.append(self.fit([eff]))
        return sorted(results, key=lambda c: rank_key(c, floor))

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

    def run(self, cands, floor, pairs, notes) -> tuple:
        """The refit, the singles and (``pairs``, when needed) the pairs: (candidates ranked
        best first, whether pairs were tried)."""
        self.refit_uncertain()
        results = self.fit_singles(cands, floor)
        if pairs and needs_pairs(results, self.refit, floor):
            return self.fit_pairs(results, floor, notes), True
        return results, False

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

    def describe(self, results):
        """Each candidate's evidence sentence (and where its per-coordinate effects act)."""
        f = features(self.data, self.baseline, self.refit_residual)
        for c in results:
            c.evidence, c.quantities = evidence(
                c, f, self.e0, data=self.data, baseline=self.baseline, variants=self.variants,
                base_p=self.base_p, without=self.without)
            c.evidence = with_location(c, self.located)
