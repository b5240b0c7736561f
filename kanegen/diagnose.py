"""Stage 9 (second part): which physical effect is missing from a model, judged on measurements.

For each candidate effect the model does not have, :func:`diagnose` adds it to the model *file*
(a model transformation: new per-DOF parameters, the effect switched on), derives, generates
and compiles it through the ordinary pipeline, fits the new parameters -- and, optionally, the
parameters the user marks uncertain -- to the data by least squares, re-simulates and records
the error. All parametric candidates are added at once to one "superset" model whose new
parameters start at zero (where it equals the original), so one compilation serves them all.

Verdicts: ``adequate`` (the baseline error is already at the noise level), ``refit`` (refitting
the uncertain parameters alone closes the gap), ``missing effect`` (a candidate, or a pair of
candidates, does), or ``unexplained``.

Candidate effects and their parameters (one per free coordinate, named after it):
  viscous_damping   c_<coord>   damper (N s/m or N m s/rad), fitted >= 0
  coulomb_friction  Fc_<coord>  Coulomb level (N or N m), fitted >= 0; smoothing speed fixed
  cubic_stiffness   k3_<coord>  cubic spring (N/m^3 or N m/rad^3), any sign
  gravity           g_fit       gravity along -z of the ground (m/s^2), >= 0
  large_motion      (none)      the nonlinear terms a linearised model drops
"""
from __future__ import annotations

import copy
import itertools
import json
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError, ModelError, did_you_mean

PARAMETRIC = ("viscous_damping", "coulomb_friction", "cubic_stiffness", "gravity")
CANDIDATES = ("large_motion",) + PARAMETRIC


@dataclass
class Candidate:
    effect: str
    error: float
    improvement: float
    parameters: dict
    evidence: str
    per_channel: dict = field(default_factory=dict)
    refitted: dict = field(default_factory=dict)   # uncertain parameters refitted with it

    def to_dict(self):
        return {"effect": self.effect, "error": self.error, "improvement": self.improvement,
                "parameters": self.parameters, "evidence": self.evidence}


@dataclass
class Diagnosis:
    baseline: dict
    failures: list
    candidates: list
    adequate: bool
    verdict: str
    noise_level: float
    refit: dict
    seconds: float
    model_file: str = ""
    model_data: dict = field(default_factory=dict)

    def to_dict(self):
        return {"baseline": self.baseline, "failures": self.failures,
                "candidates": [c.to_dict() for c in self.candidates], "adequate": self.adequate,
                "verdict": self.verdict, "noise_level": self.noise_level, "refit": self.refit,
                "seconds": self.seconds}

    def to_json(self):
        return json.dumps(self.to_dict(), indent=1)

    def summary(self):
        lines = [f"baseline error {self.baseline['error']:.4f} (noise level about "
                 f"{self.noise_level:.4f}); verdict: {self.verdict}"]
        if self.refit:
            lines.append(f"refit of uncertain parameters: error {self.refit['error']:.4f} "
                         f"{self.refit['parameters']}")
        for c in self.candidates:
            lines.append(f"  {c.effect:<34} error {c.error:.4f}  x{c.improvement:.1f} better  "
                         f"{c.parameters}\n      {c.evidence}")
        return "\n".join(lines)


# ----------------------------------------------------------------------------------------
# model transformations
# ----------------------------------------------------------------------------------------
def read_model_data(path) -> dict:
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise ModelError(f"cannot read model file: {exc.strerror}", str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"not valid TOML: {exc}", str(path)) from None


def free_coordinates(data: dict) -> list:
    """(body index, coordinate name) of every free coordinate, as the model file names them."""
    from .model import model_from_dict
    desc = model_from_dict(copy.deepcopy(data))
    out = []
    for b in desc.bodies:
        idx = next(i for i, bd in enumerate(data["body"]) if bd["name"] == b.name)
        out += [(idx, d.name) for d in b.dofs if d.prescribed is None]
    return out


def add_effect(data: dict, effect: str, friction_velocity=0.05) -> tuple:
    """A copy of a model dictionary with ``effect`` added; returns (data, {new param: start})."""
    if effect not in CANDIDATES:
        raise InputError(f"unknown effect '{effect}'{did_you_mean(effect, CANDIDATES)}; "
                         f"candidates: {', '.join(CANDIDATES)}")
    data = copy.deepcopy(data)
    from .model import default_effects, model_from_dict
    effects = list(data.get("effects") or default_effects(model_from_dict(copy.deepcopy(data))))
    if effect not in effects:
        effects.append(effect)
    data["effects"] = effects
    params = data.setdefault("parameters", {})
    new = {}
    if effect == "gravity":
        if any(str(g) not in ("0", "0.0") for g in data.get("gravity", [0, 0, 0])):
            return data, new
        params["g_fit"] = {"value": 0.0, "unit": "m/s^2"}
        data["gravity"] = [0, 0, "-g_fit"]
        new["g_fit"] = 0.0
        return data, new
    if effect == "large_motion":
        return data, new
    key, prefix, unit = {"viscous_damping": ("damping", "c_", "damper"),
                         "coulomb_friction": ("friction", "Fc_", "Coulomb level"),
                         "cubic_stiffness": ("cubic_stiffness", "k3_", "cubic spring")}[effect]
    for bi, coord in free_coordinates(data):
        body = data["body"][bi]
        dofs = body.setdefault("dof", {})
        entry = dofs.setdefault(coord, {})
        name = f"{prefix}{coord}"
        if name in params:
            continue
        old = entry.get(key)
        entry[key] = name if old in (None, 0, 0.0) else f"({old}) + {name}"
        if effect == "coulomb_friction":
            entry.setdefault("friction_velocity", friction_velocity)
        params[name] = {"value": 0.0, "unit": unit}
        new[name] = 0.0
    return data, new


def _bounds(name):
    return (-np.inf, np.inf) if name.startswith("k3_") else (0.0, np.inf)


# ----------------------------------------------------------------------------------------
# the diagnosis
# ----------------------------------------------------------------------------------------
def noise_level(data) -> float:
    """Measurement noise relative to the signal, from what a smoothing filter removes."""
    from scipy.signal import savgol_filter
    levels = []
    for d in data.channels.values():
        d = np.real(d)
        w = min(11, len(d) - (1 - len(d) % 2))
        if w < 5:
            continue
        smooth = savgol_filter(d, w, 3)
        # a cubic through 11 points keeps 4/11 of white noise: scale the removed part back up
        levels.append(np.sqrt(np.mean((d - smooth) ** 2) / (1 - 4 / w)) /
                      max(np.sqrt(np.mean(d ** 2)), 1e-300))
    return float(np.mean(levels)) if levels else 0.0


def _uncertain_default(model, data_dict):
    """Parameters of joint springs and dampers of the original model (the usual suspects)."""
    import sympy as sp
    from .model import model_from_dict
    desc = model_from_dict(copy.deepcopy(data_dict))
    names = set()
    for b in desc.bodies:
        for d in b.dofs:
            for e in (d.stiffness, d.damping):
                names |= {str(s) for s in sp.sympify(e).free_symbols}
    return [p for p in model.parameters if p in names and model.parameters[p] != 0]


def diagnose(model_file, data_file, candidates=None, uncertain=None, pairs=True,
             max_nfev=60, cache_dir=None) -> Diagnosis:
    """Rank the candidate effects by how much they reduce the model-vs-data error."""
    from .build import load
    from .model import read_model, to_toml
    from .validation import compare, read_measurement, simulate_channels, _stack
    t0 = time.perf_counter()
    model_file = Path(model_file)
    original = read_model_data(model_file)
    read_model(model_file)   # full validation with file-named errors
    base_model = load(model_file)
    data = read_measurement(data_file, base_model)
    if data.kind != "time":
        raise InputError(f"{data_file}: diagnose works on time-domain data (t,<channel>,...)")
    has = set(base_model.effects)
    cands = [c for c in (candidates or CANDIDATES) if c not in has]
    if "gravity" in cands and any(str(g) not in ("0", "0.0") for g in original.get("gravity",
                                                                                 [0, 0, 0])):
        cands.remove("gravity")
    # one superset model with every parametric candidate at zero
    superset, new_params = original, {}
    for eff in cands:
        if eff in PARAMETRIC:
            superset, added = add_effect(superset, eff)
            new_params[eff] = added
    superset["name"] = f"{original['name']}_diagnose"
    import hashlib
    from .build import cache_root
    text = to_toml(superset)
    folder = (Path(cache_dir) if cache_dir else cache_root() / "diagnose") / \
        hashlib.sha256(text.encode()).hexdigest()[:16]
    folder.mkdir(parents=True, exist_ok=True)
    sup_path = folder / f"{superset['name']}.toml"
    sup_path.write_text(text)
    model = load(sup_path)
    linear_base = "large_motion" not in has
    uncertain = _uncertain_default(base_model, original) if uncertain is None else list(uncertain)
    for u in uncertain:
        if u not in model.parameters:
            raise InputError(f"uncertain parameter '{u}' is not a parameter of "
                             f"{model_file}{did_you_mean(u, model.parameters)}")
    p0 = {k: 0.0 for eff in new_params.values() for k in eff}

    from .validation import _channels_from
    measured = [model.coordinates.index(c) for c in data.channels if c in model.coordinates]
    ic_index = measured + [model.n + i for i in measured]
    state = {"x0": None}

    def error_of(params, linear, refine=True, x0=None):
        """Residual for parameters; refine=True fits the initial state (Gauss-Newton),
        otherwise starts from x0 (or the last refined initial state)."""
        if refine or state["x0"] is None:
            sim, res = simulate_channels(model, data, params, linear, fit_initial=True)
            state["x0"] = np.concatenate([res.q[0], res.u[0]])
        else:
            pv = model.param_vector(params)
            sim, _ = _channels_from(model, data, pv, None, linear,
                                    state["x0"] if x0 is None else x0)
        return _stack(sim, data), sim

    def fit(names, fixed, linear, logs=()):
        """Least squares over `names` (log scale for the original's uncertain parameters)."""
        from scipy.optimize import least_squares
        if not names:
            r, sim = error_of(fixed, linear)
            return dict(fixed), r, sim
        # the time-domain error is far from convex in a parameter that shifts a frequency:
        # start from the best of a coarse log-spaced scan of the new parameters
        fresh = [n for n in names if n not in logs]
        if fresh:
            best_p, best_e = dict(fixed), np.sum(error_of(fixed, linear)[0] ** 2)
            signs = (1.0, -1.0) if any(n.startswith("k3_") for n in fresh) else (1.0,)
            for sign in signs:
                for mult in np.logspace(-3, 1, 17):
                    trial = dict(fixed)
                    for n in fresh:
                        trial[n] = sign * mult * _probe_scale(n, model, data)
                    with np.errstate(all="ignore"):
                        try:
                            e = np.sum(error_of(trial, linear)[0] ** 2)
                        except (InputError, ValueError, np.linalg.LinAlgError):
                            continue   # an unstable trial (e.g. a negative cubic spring)
                    if not np.isfinite(e):
                        continue
                    if e < best_e:
                        best_p, best_e = trial, e
            fixed = best_p
        error_of(fixed, linear)      # refine the initial state at the chosen start
        x0_start = state["x0"].copy()
        start = np.array([np.log(fixed[n]) if n in logs else fixed[n] for n in names])
        lo = np.array([-np.inf if n in logs else _bounds(n)[0] for n in names])
        hi = np.array([np.inf if n in logs else _bounds(n)[1] for n in names])

        def unpack(z):
            p = dict(fixed)
            for n, v in zip(names, z):
                p[n] = float(np.exp(v)) if n in logs else float(v)
            return p

        n_p = len(names)
        n_res = sum(len(v) for v in data.channels.values())

        def res(z):   # parameters, then the initial state of the measured coordinates
            x0 = x0_start.copy()
            x0[ic_index] = z[n_p:]
            with np.errstate(all="ignore"):
                try:
                    r = error_of(unpack(z[:n_p]), linear, refine=False, x0=x0)[0]
                except (InputError, ValueError, np.linalg.LinAlgError):
                    r = np.full(n_res, 1e3)
            return np.where(np.isfinite(r), r, 1e3)
        start = np.concatenate([start, x0_start[ic_index]])
        lo = np.concatenate([lo, np.full(len(ic_index), -np.inf)])
        hi = np.concatenate([hi, np.full(len(ic_index), np.inf)])
        # a scale for parameters starting at zero: what one unit of each does to the residual
        scale = []
        for n in names:
            scale.append(1.0 if n in logs else _probe_scale(n, model, data))
        ic_scale = np.abs(x0_start[ic_index]) + 1e-3
        scale = scale + list(ic_scale)
        start = np.clip(start, lo, hi)
        if fresh and len(fresh) < len(names):
            # stage 1: the new parameters alone, so an uncertain stiffness cannot absorb
            # (badly) what a missing effect explains; stage 2 below frees everything
            idx = [names.index(n) for n in fresh]

            def res1(zf):
                z = start.copy()
                z[idx] = zf
                return res(z)
            s1 = least_squares(res1, start[idx], bounds=(lo[idx], hi[idx]),
                               x_scale=np.array(scale)[idx], max_nfev=max_nfev, method="trf")
            start[idx] = s1.x
        sol = least_squares(res, start, bounds=(lo, hi), x_scale=np.array(scale),
                            max_nfev=max_nfev, method="trf")
        p = unpack(sol.x[:n_p])
        r = sol.fun
        x0 = x0_start.copy()
        x0[ic_index] = sol.x[n_p:]
        _, sim = error_of(p, linear, refine=False, x0=x0)
        return p, r, sim

    base_p = {**{k: base_model.parameters[k] for k in uncertain}, **p0}
    baseline = compare(model, data, params=base_p, linear=linear_base)
    e0 = baseline.error
    nl = noise_level(data)
    floor = 1.5 * nl + 1e-3
    logs = set(uncertain)
    refit = {}
    if uncertain:
        p_r, r_r, _ = fit(uncertain, base_p, linear_base, logs)
        e_r = _mean_error(r_r, data)
        refit = {"error": e_r, "parameters": {k: p_r[k] for k in uncertain}}
    results = []
    for eff in cands:
        names = list(new_params.get(eff, {})) + uncertain
        linear = False if eff == "large_motion" else linear_base
        p, r, sim = fit(names, base_p, linear, logs)
        e = _mean_error(r, data)
        results.append(Candidate(eff, e, e0 / max(e, 1e-300),
                                 {k: p[k] for k in new_params.get(eff, {})},
                                 "", {c: float(np.sqrt(np.mean((sim[c] - d) ** 2)) /
                                               max(np.sqrt(np.mean(d ** 2)), 1e-300))
                                      for c, d in data.channels.items()},
                                 {k: p[k] for k in uncertain}))
    results.sort(key=lambda c: c.error)
    tried_pairs = False
    if pairs and results and results[0].error > floor and len(results) >= 2:
        tried_pairs = True
        top = [c.effect for c in results[:4]]
        for a, b in itertools.combinations(top, 2):
            names = list(new_params.get(a, {})) + list(new_params.get(b, {})) + uncertain
            linear = False if "large_motion" in (a, b) else linear_base
            p, r, _ = fit(names, base_p, linear, logs)
            e = _mean_error(r, data)
            params = {k: p[k] for k in list(new_params.get(a, {})) + list(new_params.get(b, {}))}
            results.append(Candidate(f"{a}+{b}", e, e0 / max(e, 1e-300), params, "",
                                     refitted={k: p[k] for k in uncertain}))
        results.sort(key=lambda c: c.error)
    features = _features(data, baseline)
    for c in results:
        c.evidence = _evidence(c, features, e0)
    if e0 <= floor:
        verdict, adequate = "adequate: the error is at the noise level", True
    elif refit and refit["error"] <= floor and (not results or refit["error"] <=
                                                  1.2 * results[0].error):
        verdict, adequate = "refit: parameters are off, no effect is missing", False
    elif results and results[0].error <= max(floor, 0.34 * e0):
        best = results[0]
        verdict = (f"missing effect: {best.effect}" + (" (a pair: no single candidate closes "
                                                        "the gap)" if "+" in best.effect else ""))
        adequate = False
    else:
        verdict = ("unexplained: no candidate" + (" or pair" if tried_pairs else "") +
                   " brings the error near the noise level")
        adequate = False
    return Diagnosis({"error": e0, "per_channel": baseline.per_channel},
                     baseline.failures, results, adequate, verdict, nl, refit,
                     time.perf_counter() - t0, str(model_file), original)


def _mean_error(r, data):
    n = len(next(iter(data.channels.values())))
    parts = r.reshape(len(data.channels), n)
    return float(np.mean(np.sqrt(np.mean(parts ** 2, axis=1))))


def _probe_scale(name, model, data):
    """Typical size of a candidate parameter from the model's own linear dynamics: critical
    damping 2 sqrt(k m), a Coulomb level of k q_rms, a cubic spring doubling k at q_rms."""
    key = (id(model), name)
    if key in _SCALES:
        return _SCALES[key]
    lin = model.linearize()
    coord = name.split("_", 1)[1] if "_" in name else ""
    i = model.coordinates.index(coord) if coord in model.coordinates else 0
    m_i = float(lin.M[i, i])
    k_i = float(lin.K[i, i])
    if k_i <= 0:
        k_i = m_i * (2 * np.pi * 1.0) ** 2
    q = data.channels.get(coord)
    q_rms = float(np.sqrt(np.mean(np.real(q) ** 2))) if q is not None else 0.1
    q_rms = max(q_rms, 1e-9)
    scale = {"c": 2 * np.sqrt(k_i * m_i), "Fc": k_i * q_rms, "k3": k_i / q_rms ** 2}.get(
        name.split("_", 1)[0], 1.0)
    if name == "g_fit":
        scale = 9.81
    _SCALES[key] = scale
    return scale


_SCALES = {}


# ----------------------------------------------------------------------------------------
# evidence from the residual
# ----------------------------------------------------------------------------------------
def _features(data, baseline):
    out = {}
    name = next(iter(data.channels))
    d = np.real(data.channels[name])
    m = np.real(baseline.model[name])
    t = data.x
    out["amplitude_exponent"] = baseline.dependence.get(name, {}).get("amplitude_exponent", 0.0)
    for key, sig in (("data", d), ("model", m)):
        s = sig - np.mean(sig)
        peaks = [i for i in range(1, len(s) - 1) if s[i] > s[i - 1] and s[i] >= s[i + 1]
                 and s[i] > 0]
        amps = s[peaks]
        out[f"{key}_peaks"] = (t[peaks], amps)
        zc = np.where(np.diff(np.sign(s)) > 0)[0]
        out[f"{key}_periods"] = np.diff(t[zc]) if len(zc) > 2 else np.array([])
    ta, aa = out["data_peaks"]
    if len(aa) >= 4 and np.all(aa > 0):
        lin = np.polyfit(ta, aa, 1, full=True)[1]
        exp = np.polyfit(ta, np.log(aa), 1)
        exp_fit = np.exp(np.polyval(exp, ta))
        ss_lin = float(lin[0]) if len(lin) else 0.0
        ss_exp = float(np.sum((aa - exp_fit) ** 2))
        out["envelope"] = "linear" if ss_lin < 0.5 * ss_exp else "exponential"
        out["decay_data"] = float(aa[-1] / aa[0])
    tm, am = out["model_peaks"]
    if len(am) >= 2:
        out["decay_model"] = float(am[-1] / am[0])
    pd, pm = out["data_periods"], out["model_periods"]
    if len(pd) >= 2 and len(pm) >= 2:
        out["period_ratio"] = float(np.mean(pd) / np.mean(pm))
        # does the data's period change as its amplitude decays? (first vs last third)
        k = max(1, len(pd) // 3)
        out["period_drift"] = float(np.mean(pd[-k:]) / np.mean(pd[:k]) - 1)
    return out


def _evidence(c, f, e0):
    gain = f"error {e0:.3f} -> {c.error:.3f}"
    decay_d, decay_m = f.get("decay_data"), f.get("decay_model")
    drift = f.get("period_drift")
    ratio = f.get("period_ratio")
    expo = f.get("amplitude_exponent", 0.0)
    parts = []
    if c.effect.startswith("viscous_damping") and decay_d is not None and decay_m is not None:
        parts.append(f"the measured oscillation decays to {decay_d:.2f} of its first peak, the "
                     f"model's to {decay_m:.2f}; envelope {f.get('envelope', 'n/a')}")
    if c.effect.startswith("coulomb_friction") or "+coulomb" in c.effect:
        env = f.get("envelope", "n/a")
        parts.append(f"decay envelope is {env}" + (", not exponential" if env == "linear"
                                                   else ""))
    if "cubic_stiffness" in c.effect and drift is not None:
        parts.append(f"oscillation period changes by {100 * drift:+.1f} % as the amplitude "
                     "decays: the frequency depends on amplitude")
    if "large_motion" in c.effect:
        parts.append(f"residual grows with amplitude (exponent {expo:.2f})" +
                     (f" and the period drifts {100 * drift:+.1f} % as the motion decays"
                      if drift is not None else ""))
    if "gravity" in c.effect and ratio is not None:
        parts.append(f"the measured period is {ratio:.3f} x the model's at every amplitude: a "
                     "missing restoring force")
    return "; ".join(parts + [gain])


def apply_candidate(diagnosis: Diagnosis, out_path, index=0, overwrite=False) -> Path:
    """Write a new model file with candidate ``index`` (default: the best) added and its fitted
    values (and the refitted uncertain parameters) as defaults. Never overwrites a file unless
    ``overwrite``; the user's model file is only read."""
    from .model import read_model, to_toml
    out_path = Path(out_path)
    if not diagnosis.candidates:
        raise InputError("no candidate to apply (the model already has every candidate effect)")
    if out_path.resolve() == Path(diagnosis.model_file).resolve() and not overwrite:
        raise InputError(f"{out_path}: refusing to overwrite the model file itself "
                         "(choose another output, or pass overwrite)")
    if out_path.exists() and not overwrite:
        raise InputError(f"{out_path} exists; choose another name or pass overwrite")
    cand = diagnosis.candidates[index]
    data = copy.deepcopy(diagnosis.model_data)
    for eff in cand.effect.split("+"):
        data, _ = add_effect(data, eff)
    params = data["parameters"]
    for k, v in {**cand.refitted, **cand.parameters}.items():
        entry = params.get(k)
        if isinstance(entry, dict):
            entry["value"] = float(v)
        else:
            params[k] = float(v)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(f"# {Path(diagnosis.model_file).name} + {cand.effect}, fitted by "
                        f"kanegen diagnose (error {diagnosis.baseline['error']:.4g} -> "
                        f"{cand.error:.4g})\n" + to_toml(data))
    read_model(out_path)   # it must be a valid model
    return out_path
