"""The compliant-joint candidate: a degree of freedom the model holds fixed, released with a
fitted spring and damper -- a missing DOF (a mount that gives, a joint that is not as rigid as
drawn). The user marks what could be compliant (``compliant=["mount.tx", ...]``, the body
and the primitive tx ... rz); each release is its own model structure (one build each, in the
diagnose cache), fitted with the uncertain parameters, and the best release is the candidate
(its location). Parameters, for the released coordinate ``<body>_<primitive>``:

  kc_<coordinate>  the joint's stiffness (N/m or N m/rad), > 0, from stiff to soft
  cc_<coordinate>  its damper (N s/m or N m s/rad), >= 0

A release is a change of structure, not nested in the refit at finite values (the model is
the limit of an infinite stiffness): it counts as its two parameters in the likelihood-ratio
test."""
from __future__ import annotations

import copy
from contextlib import contextmanager

import numpy as np

from ...errors import InputError, did_you_mean
from ...loader import load
from ...model import Model
from ...model.edits import PRIMITIVES, joint_primitives, release_dof, set_parameters
from ...model.writer import to_toml
from .candidates import Candidate, cached_model_file
from .coarse import content_frequency
from .features import spectral_peaks
from .fit import FAILURES, mean_error
from .sensors import model_parameters
from .verdict import rank_key, relative_shift

EFFECT = "compliant_joint"
# the released mode starts this many times above the record's content (a stiff joint), and
# its damper at this share of critical
START_ABOVE = 3.0
START_DAMPING = 0.05


def check_releases(releases, data: dict, source) -> list:
    """[(body, primitive)] of the user's ``releases`` ("body.primitive"), each a body of the
    model file (dictionary ``data``) whose joint does not move along that primitive yet."""
    bodies = {b.get("name"): b for b in data.get("body", [])}
    out = []
    for r in releases or []:
        body, _, prim = str(r).rpartition(".")
        if body not in bodies:
            raise InputError(f"compliant '{r}': no body '{body}' in {source}"
                             f"{did_you_mean(body, list(bodies))} (give body.primitive, "
                             f"e.g. {next(iter(bodies), 'mount')}.tx)")
        if prim not in PRIMITIVES:
            raise InputError(f"compliant '{r}': the primitive must be one of "
                             f"{', '.join(PRIMITIVES)}")
        if prim in joint_primitives(bodies[body]):
            raise InputError(f"compliant '{r}': the joint of '{body}' already moves along "
                             f"{prim}")
        out.append((body, prim))
    return out


def released_model_data(data: dict, body, prim, values=None) -> dict:
    """A model dictionary with ``prim`` of ``body`` released, its spring kc_<coordinate> and
    damper cc_<coordinate> as parameters (``values``: their numbers; 1 and 0 when not given),
    viscous damping switched on for the damper."""
    coord = f"{body}_{prim}"
    kind = prim[0]
    values = values or {}
    model = release_dof(Model.from_dict(copy.deepcopy(data)), body, prim,
                        stiffness=f"kc_{coord}", damping=f"cc_{coord}")
    model = set_parameters(model, {
        f"kc_{coord}": (float(values.get(f"kc_{coord}", 1.0)), ("N/m", "N m/rad")[kind == "r"],
                        "compliant joint's stiffness"),
        f"cc_{coord}": (float(values.get(f"cc_{coord}", 0.0)),
                        ("N s/m", "N m s/rad")[kind == "r"], "compliant joint's damper")})
    out = model.to_dict()
    effects = out.get("effects")
    if effects is not None and "viscous_damping" not in effects:
        out["effects"] = list(effects) + ["viscous_damping"]
    return out


def release_model(superset: dict, body, prim, folder, name):
    """The superset model with ``prim`` of ``body`` released (a spring kc_ and damper cc_ at
    it, both 0 until set), built through the ordinary path: (compiled model, coordinate)."""
    coord = f"{body}_{prim}"
    data = released_model_data(superset, body, prim)
    data["name"] = f"{name}_{coord}"
    return load(cached_model_file(folder, data["name"], to_toml(data))), coord


def start_values(model, coord, base_p, data) -> dict:
    """kc placing the released mode START_ABOVE times above the record's content (its own
    inertia from the linearisation), cc at START_DAMPING of that mode's critical damping."""
    i = model.coordinates.index(coord)
    m_ii = float(model.linearize(p={**model_parameters(base_p), f"kc_{coord}": 1.0}).M[i, i])
    top = content_frequency(data) if data.kind == "time" else float(np.max(data.x))
    k = max(m_ii, 1e-9) * (2 * np.pi * START_ABOVE * max(top, 1e-3)) ** 2
    return {f"kc_{coord}": k, f"cc_{coord}": START_DAMPING * 2 * np.sqrt(k * max(m_ii, 1e-9))}


@contextmanager
def states_of(fitter, base, released):
    """The fitter's initial states (the baseline's and the data's, kept in the base model's
    coordinate order ``base``) in the order of a release model's coordinates ``released``
    while its fits run; the released coordinate starts at rest (at its equilibrium: it is not
    measured)."""
    n, n2 = len(base), len(released)
    where = [released.index(c) for c in base]
    kinds = [fitter.kind] + ([fitter.full] if fitter.full is not fitter.kind else [])
    saved = [(k.x_start, k.x_data) for k in kinds]

    def mapped(x):
        if x is None:
            return None
        out = np.zeros(2 * n2)
        out[where] = x[:n]
        out[[n2 + j for j in where]] = x[n:]
        return out
    try:
        for k in kinds:
            k.x_start, k.x_data = mapped(k.x_start), mapped(k.x_data)
        yield
    finally:
        for k, (xs, xd) in zip(kinds, saved, strict=True):
            k.x_start, k.x_data = xs, xd


def fit_releases(search, releases, folder, name, floor) -> Candidate | None:
    """Each release fitted (its spring and damper with the uncertain parameters); the best one
    (by the ranking of the other candidates) is the candidate, the others named in its
    location."""
    from .search import channel_errors  # (search imports this module)
    fits = []
    for body, prim in releases:
        try:
            model, coord = release_model(search.variants.superset, body, prim, folder, name)
            start = start_values(model, coord, search.base_p, search.data)
            own = list(start)
            scales = {**search.scales, **start}
            with states_of(search.fitter, search.model.coordinates, model.coordinates):
                fitted = search.fitter.run(model, own + search.uncertain,
                                           {**search.base_p, **{n: 0.0 for n in own}},
                                           search.linear_base, search.logs, scales)
        except FAILURES:
            continue
        if fitted is None:
            continue
        p, r, sim, x0, sure = fitted
        e = mean_error(r, search.data)
        cand = Candidate(EFFECT, e, search.e0 / max(e, 1e-300), {n: p[n] for n in own}, "",
                         channel_errors(sim, search.data),
                         {k: p[k] for k in search.uncertain},
                         relative_shift(p, search.base_p, search.uncertain), False, x0=x0,
                         model=sim, uncertainty=sure)
        cand.released = f"{body}.{prim}"
        fits.append(cand)
    if not fits:
        return None
    fits.sort(key=lambda c: rank_key(c, floor))
    best = fits[0]
    best.extra_parameters = 2
    tried = ", ".join(f"{c.released} {c.error:.4g}" for c in fits)
    blind = [f"{b}.{p}" for b, p in releases if f"{b}.{p}" not in [c.released for c in fits]]
    if blind:
        tried += f"; {', '.join(blind)}: no effect on the measured channels (or failed)"
    search.located[EFFECT] = f"errors of the {len(fits)} releases tried: {tried}"
    return best


def extra_resonance_items(c, data, reference):
    """A mode the model lacks: the strongest line of what the refit leaves (measured minus
    ``reference``, the refit's channels) against the model's own resonances, on the channel
    where that residual is largest -- a released DOF adds a mode of its own."""
    from .evidence import hz, item
    if data.kind != "time" or reference is None:
        return []
    chans = [ch for ch in data.channels if ch in reference]
    if not chans:
        return []
    res = {ch: np.real(np.asarray(data.channels[ch]) - np.asarray(reference[ch])) /
           max(float(np.std(np.real(data.channels[ch]))), 1e-300) for ch in chans}
    ch = max(chans, key=lambda k: float(np.std(res[k])))
    fr, fm = spectral_peaks(res[ch], data.x, count=3), spectral_peaks(reference[ch], data.x)
    if not (fr and fm):
        return []
    # lines of the residual more than 10 % from every resonance of the model
    extra = [f for f in fr if min(abs(f / g - 1) for g in fm) > 0.1]
    c.quantities["residual_lines_hz"] = [float(f) for f in fr]
    return [item("residual_lines_hz", [float(f) for f in fr], "a line away from every "
                 "resonance of the model (a mode it lacks)", "only at the model's resonances "
                 "(a wrong parameter)", bool(extra), f"what the refit leaves of {ch} has its "
                 f"strongest lines at {hz(fr)}, the model's resonances {hz(fm)}" +
                 (f": {hz(extra)} is a mode the model lacks" if extra else ""))]
