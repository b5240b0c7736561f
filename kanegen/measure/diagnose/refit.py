"""Which parameters a diagnosis refits with every candidate: the model's physical ones (not
those of its experiment), of them the ones the data identify by sensitivity and
identifiability, or the user's own list (``--uncertain``). Units are the parameters' own."""
from __future__ import annotations

import copy

import numpy as np
import sympy as sp

from ...errors import InputError, did_you_mean
from ...model.reader import model_from_dict
from .fit import FAILURES

MAX_UNCERTAIN = 6      # parameters a refit moves by default, the most telling first
# a parameter is left out of the default refit when its Jacobian column is spanned by those
# of the parameters kept to within this fraction of its length (an exactly spanned column came
# out at 0.003 from its finite differences) ...
SPANNED = 0.01
# ... or when a change of it by IDENTIFIABLE_STEP moves the residual (its part off the kept
# parameters' columns) by less than the noise
IDENTIFIABLE_STEP = 0.05


def physical_parameters(model, data_dict) -> list:
    """The parameters of the model's physics, nonzero, in the model's order, each with its
    suspect rank: 0 joint springs, dampers and laws (and a rod's stiffness and damping), 1
    masses and inertias, 2 geometry (mass-centre positions, joint locations, rod lengths) --
    not those of its experiment (prescribed motions, loads, ground motion, gravity), which a
    refit must not move to stand in for a missing effect. {name: rank}."""
    desc = model_from_dict(copy.deepcopy(data_dict))

    def names(*exprs):
        out = set()
        for e in exprs:
            out |= {str(x) for x in sp.sympify(e).free_symbols}
        return out
    laws, inertia, geometry, experiment = set(), set(), set(), set()
    for b in desc.bodies:
        inertia |= names(b.mass, *[x for row in b.inertia for x in row])
        geometry |= names(*b.mass_centre, *b.location)
        for d in b.dofs:
            laws |= names(d.stiffness, d.damping, d.cubic_stiffness, d.friction)
            if d.prescribed is not None:
                experiment |= names(*d.prescribed.args.values())
        if b.elastic is not None:
            r = b.elastic
            laws |= names(r.young, r.damping, r.transverse_stiffness)
            inertia |= names(r.density, r.area)
            geometry |= names(r.length)
    for load in desc.loads:
        experiment |= names(*load.law.args.values())
    if desc.ground_motion is not None:
        experiment |= names(*desc.ground_motion.law.args.values())
    experiment |= names(*desc.gravity)
    rank = {}
    for k, group in enumerate((laws, inertia, geometry)):
        for n in group - experiment:
            rank.setdefault(n, k)
    return {p: rank[p] for p in model.parameters if p in rank and model.parameters[p] != 0}


def uncertain_parameters(model, original, uncertain, model_file):
    """The parameters the user names refitted with every candidate (``uncertain``, checked),
    or None for the default (chosen by :func:`identifiable_parameters`)."""
    if uncertain is None:
        return None
    uncertain = list(uncertain)
    for u in uncertain:
        if u not in model.parameters:
            raise InputError(f"uncertain parameter '{u}' is not a parameter of "
                             f"{model_file}{did_you_mean(u, model.parameters)}")
    return uncertain


def identifiable_parameters(fitter, model, params, linear, names, noise, pool) -> tuple:
    """Of the physical parameters ``names``, those a refit can identify from the data, by
    sensitivity and identifiability: each one's Jacobian column (the residual's change with a
    0.1 % change of it either way, at the baseline), taken in suspect order (``names``:
    {name: rank}, see :func:`physical_parameters`: springs and dampers, then masses, then
    geometry; the most
    telling first within a rank) -- a parameter whose column those already kept span to within
    SPANNED is left out (one DOF's free decay shows k/m, not k and m: the mass goes), and so is
    one whose IDENTIFIABLE_STEP change moves the residual, beyond what the parameters kept can
    do, by less than the noise (a receptance shows the mass: kept); at most
    MAX_UNCERTAIN. Returns (kept, {left out: why})."""
    r0 = fitter.residual(model, params, linear)[0]

    def column(n):
        # central differences: far from the data the residual is strongly curved in a
        # parameter (a phase drift), and a forward difference's first-order error made an
        # exactly spanned column look 2 % independent
        try:
            with np.errstate(all="ignore"):
                rp, rm = (fitter.residual(model, {**params, n: params[n] * f}, linear)[0]
                          for f in (1.001, 1 / 1.001))
        except FAILURES:
            return None
        col = (rp - rm) / (2 * np.log(1.001))
        return col if np.all(np.isfinite(col)) else None
    cols = dict(zip(names, pool.map(column, names), strict=True))
    why = {n: "its change does not move the residual (or fails)" for n, c in cols.items()
           if c is None}
    noise_norm = max(noise, 1e-4) * np.sqrt(len(r0))
    live = [n for n in names if cols[n] is not None]
    weak = [n for n in live if IDENTIFIABLE_STEP * np.linalg.norm(cols[n]) < noise_norm]
    why.update({n: f"a {100 * IDENTIFIABLE_STEP:.0f} % change of it moves the residual by less "
                "than the noise" for n in weak})
    live = [n for n in live if n not in weak]
    if not live:
        return [], why
    # in suspect order (then the most telling first), each kept unless the columns kept
    # already span it: its part off their span, relative to its length
    order = sorted(live, key=lambda n: (names[n], -np.linalg.norm(cols[n])))
    kept, basis = [], np.zeros((len(r0), 0))
    for n in order:
        c = cols[n]
        off = c - basis @ (basis.T @ c)
        # spanned: its own part is a rounding of the others', or too small to show over noise
        spanned = np.linalg.norm(off) < SPANNED * np.linalg.norm(c) or \
            IDENTIFIABLE_STEP * np.linalg.norm(off) < noise_norm
        if spanned or len(kept) >= MAX_UNCERTAIN:
            why[n] = (f"its effect on the channels is that of {', '.join(kept)}"
                      if spanned else f"beyond the {MAX_UNCERTAIN} most telling parameters")
            continue
        kept.append(n)
        basis = np.column_stack([basis, off / np.linalg.norm(off)])
    return [n for n in names if n in kept], why
