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
  gravity           g_fit       gravity along -z of the ground (m/s^2), >= 0; when the file
                    (or g_scale) gives a gravity vector but not the effect: that vector times
                                g_scale (dimensionless, >= 0)
  large_motion      (none)      the nonlinear terms a linearised model drops
  centrifugal       (none)      terms quadratic in the prescribed rotation rates
  coriolis          (none)      cross terms of the coordinates' rates and the prescribed rates
centrifugal and coriolis apply to models with a prescribed rotation (a turntable, a rotating
rod); they are switched at code generation, so each combination is its own build of the
superset model (built in parallel, cached by the generated code's hash). coulomb_friction and
cubic_stiffness have no linear part: a small-motion model (no large_motion) keeps its
linearised kinematics and gets the joint laws in full (CompiledModel.joint_law_remainder).
Per-coordinate effects are located first (a score test at the refit, see _screen) and fitted
at the coordinates that tell.

Parsimony: when a single candidate reaches the noise level only by moving an uncertain
parameter by more than REFIT_SHIFT (relative), pairs are tried as well, and a candidate or pair
that reaches the noise level with the model's own values ranks first (at a single spin rate a
centrifugal term and a softer spring are indistinguishable; the sentence says so).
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

from ...errors import InputError, ModelError, did_you_mean
from ..channels import measured_inputs, stacked_residuals

PARAMETRIC = ("viscous_damping", "coulomb_friction", "cubic_stiffness", "gravity")
COMPILED = ("centrifugal", "coriolis")          # one build per combination
# no linear part: invisible in a transfer function
NONLINEAR = ("large_motion", "coulomb_friction", "cubic_stiffness")
CANDIDATES = ("large_motion", "centrifugal", "coriolis") + PARAMETRIC
PER_DOF = {"viscous_damping": "c_", "coulomb_friction": "Fc_", "cubic_stiffness": "k3_"}
MAX_LOCAL = 3      # a per-coordinate effect is fitted at its most telling coordinates first
REFIT_SHIFT = 0.01
NEGLIGIBLE = 2e-3     # a fitted parameter below this fraction of its probe scale counts as zero


@dataclass
class Candidate:
    effect: str
    error: float
    improvement: float
    parameters: dict
    evidence: str
    per_channel: dict = field(default_factory=dict)
    refitted: dict = field(default_factory=dict)   # uncertain parameters refitted with it
    shift: float = 0.0          # largest relative change of an uncertain parameter it needed
    negligible: bool = False    # its own fitted parameters are ~0: it explains nothing itself
    x0: object = field(default=None, repr=False)             # fitted initial state
    model: dict = field(default_factory=dict, repr=False)   # channel -> fitted model samples

    def to_dict(self):
        return {"effect": self.effect, "error": self.error, "improvement": self.improvement,
                "parameters": self.parameters, "evidence": self.evidence,
                "per_channel": self.per_channel, "refitted": self.refitted,
                "refit_shift": self.shift}


@dataclass
class Diagnosis:
    """What :func:`diagnose` found: ``baseline`` (error, per channel), ``failures`` (worst
    windows), ``candidates`` (best first), ``verdict``, ``adequate``, ``noise_level``,
    ``refit`` (the uncertain parameters alone), timings; ``plot()`` draws it."""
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
    notes: list = field(default_factory=list)
    tried_pairs: bool = False
    floor: float = 0.0
    build_seconds: float = 0.0
    simulations: int = 0
    comparison: object = field(default=None, repr=False)    # baseline Comparison
    measurement: object = field(default=None, repr=False)

    @property
    def best(self):
        return self.candidates[0] if self.candidates else None

    def to_dict(self):
        return {"baseline": self.baseline, "failures": self.failures,
                "candidates": [c.to_dict() for c in self.candidates], "adequate": self.adequate,
                "verdict": self.verdict, "noise_level": self.noise_level, "refit": self.refit,
                "pairs_tried": self.tried_pairs, "notes": self.notes, "seconds": self.seconds,
                "build_seconds": self.build_seconds, "simulations": self.simulations}

    def to_json(self):
        return json.dumps(self.to_dict(), indent=1)

    def summary(self):
        lines = [f"baseline error {self.baseline['error']:.4f} (noise level about "
                 f"{self.noise_level:.4f}); verdict: {self.verdict}"]
        if self.refit:
            lines.append(f"refit of uncertain parameters alone: error {self.refit['error']:.4f} "
                         f"{_fmt(self.refit['parameters'])}")
        if self.tried_pairs:
            lines.append("no single candidate closed the gap with the model's own values: "
                         "pairs were tried")
        for c in self.candidates:
            lines.append(f"  {c.effect:<34} error {c.error:.4f}  x{c.improvement:.1f} better  "
                         f"{_fmt(c.parameters)}\n      {c.evidence}")
        lines += [f"note: {n}" for n in self.notes]
        lines.append(f"({self.seconds:.1f} s, of which builds {self.build_seconds:.1f} s; "
                     f"{self.simulations} simulations)")
        return "\n".join(lines)


    def plot(self, path=None, after=None, after_label=None, max_channels=4):
        """Per channel: the measurement, the model as given and the model with the best
        candidate (or ``after``: channel -> samples) overlaid, both residuals beneath."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        best = self.best
        if after is None and best is not None:
            after, after_label = best.model, f"with {best.effect}"
        t = self.measurement.x
        chans = list(self.baseline["per_channel"])[:max_channels]
        fig, axes = plt.subplots(2 * len(chans), 1, figsize=(10, 3.4 * len(chans) + 0.6),
                                 sharex=True, squeeze=False,
                                 gridspec_kw={"height_ratios": [2.2, 1] * len(chans)})
        for k, ch in enumerate(chans):
            a1, a2 = axes[2 * k][0], axes[2 * k + 1][0]
            freq = self.measurement.kind == "frequency"
            conv = np.abs if freq else np.real
            d = conv(self.measurement.channels[ch])
            m0 = conv(self.comparison.model[ch])
            e0 = self.baseline["per_channel"][ch]["error"]
            a1.plot(t, d, color="0.1", lw=2.6, label="measurement")
            a1.plot(t, m0, color="C3", lw=1.0, ls="--",
                    label=f"model as given{'' if freq else ', initial state fitted'} "
                          f"({e0:.3f})")
            a2.plot(t, m0 - d, color="C3", lw=0.9, label="model as given")
            if after is not None:
                m1 = conv(after[ch])
                raw = self.measurement.channels[ch]
                e1 = float(np.sqrt(np.mean(np.abs(after[ch] - raw) ** 2)) /
                           max(np.sqrt(np.mean(np.abs(raw) ** 2)), 1e-300))
                a1.plot(t, m1, color="#7CFC00", lw=0.9, label=f"{after_label} ({e1:.3f})")
                a2.plot(t, m1 - d, color="C2", lw=0.9, label=after_label)
            if freq:
                a1.set_yscale("log")
            a1.set_ylabel(f"|{ch}|" if freq else ch, fontsize=9)
            a1.set_title(f"{ch}: measurement and models (NRMSE in brackets)", fontsize=10,
                         loc="left")
            a1.legend(fontsize=8, loc="upper right", framealpha=0.85)
            a2.set_ylabel("|model| - |data|" if freq else "model - data", fontsize=9)
            a2.legend(fontsize=7, loc="upper right", framealpha=0.85)
            for a in (a1, a2):
                a.grid(alpha=0.3)
                a.tick_params(labelsize=8)
        axes[-1][0].set_xlabel("frequency (Hz)" if self.measurement.kind == "frequency"
                               else "time (s)", fontsize=9)
        fig.suptitle(f"{Path(self.model_file).name}: {self.verdict}", fontsize=10)
        fig.tight_layout()
        if path:
            fig.savefig(path, dpi=110)
            plt.close(fig)
        return fig


def _fmt(params):
    return "{" + ", ".join(f"{k}: {v:.4g}" for k, v in params.items()) + "}"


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
    """(body index, coordinate name) of every free coordinate of a ``[[body]]`` table, as the
    model file names them (coordinates of other tables, e.g. rods, get no per-DOF candidate)."""
    from ...model.reader import model_from_dict
    desc = model_from_dict(copy.deepcopy(data))
    names = [bd.get("name") for bd in data.get("body", [])]
    out = []
    for b in desc.bodies:
        if b.name not in names:
            continue
        idx = names.index(b.name)
        out += [(idx, d.name) for d in b.dofs if d.prescribed is None]
    return out


def has_prescribed_rotation(data: dict) -> bool:
    """Whether a model (dictionary) has a prescribed rotation: a moving frame for centrifugal
    and Coriolis terms."""
    from ...model.reader import model_from_dict
    desc = model_from_dict(copy.deepcopy(data))
    return any(d.prescribed is not None and d.kind == "r" for b in desc.bodies for d in b.dofs)


def _gravity_given(data: dict) -> bool:
    return any(str(g).strip() not in ("0", "0.0", "-0.0") for g in data.get("gravity", [0, 0, 0]))


def add_effect(data: dict, effect: str, friction_velocity=0.05, coordinates=None) -> tuple:
    """A copy of a model dictionary with ``effect`` added; returns (data, {new param: start}).

    Parametric effects get one new parameter per free coordinate (or ``g_fit`` / ``g_scale``)
    at zero, so the result equals the original until they are fitted; ``coordinates`` limits
    a per-coordinate effect to those coordinates."""
    if effect not in CANDIDATES:
        raise InputError(f"unknown effect '{effect}'{did_you_mean(effect, CANDIDATES)}; "
                         f"candidates: {', '.join(CANDIDATES)}")
    data = copy.deepcopy(data)
    from ...model.description import EFFECTS, default_effects
    from ...model.reader import model_from_dict
    effects = list(data["effects"] if data.get("effects") is not None else
                   default_effects(model_from_dict(copy.deepcopy(data))))
    if effect not in effects:
        effects.append(effect)
    data["effects"] = [e for e in EFFECTS if e in effects]   # canonical order: stable builds
    params = data.setdefault("parameters", {})
    new = {}
    if effect in COMPILED:
        if not has_prescribed_rotation(data):
            raise InputError(f"effect '{effect}' needs a prescribed rotation (a DOF with "
                             "'prescribed = {{ type = \"constant_rate\", ... }}'); the model "
                             "has none")
        return data, new
    if effect == "gravity":
        if "g_fit" in params or "g_scale" in params:
            return data, new
        if _gravity_given(data):
            params["g_scale"] = {"value": 0.0, "unit": "1"}
            data["gravity"] = [f"({g})*g_scale" for g in data["gravity"]]
            new["g_scale"] = 0.0
        else:
            params["g_fit"] = {"value": 0.0, "unit": "m/s^2"}
            data["gravity"] = [0, 0, "-g_fit"]
            new["g_fit"] = 0.0
        return data, new
    if effect == "large_motion":
        return data, new
    key, prefix, unit = {"viscous_damping": ("damping", "c_", "damper"),
                         "coulomb_friction": ("friction", "Fc_", "Coulomb level"),
                         "cubic_stiffness": ("cubic_stiffness", "k3_", "cubic spring")}[effect]
    free = free_coordinates(data)
    if coordinates is not None:
        names = [c for _, c in free]
        for c in coordinates:
            if c not in names:
                raise InputError(f"'{c}' is not a free coordinate of the model"
                                 f"{did_you_mean(c, names)}")
        free = [(bi, c) for bi, c in free if c in coordinates]
    for bi, coord in free:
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
def _removed_noise(x, robust=False):
    """White-noise standard deviation of a sampled signal from what a local cubic
    (Savitzky-Golay) filter removes: the residual at a sample keeps 1 - h of the noise variance,
    h the filter's central weight. Over windows of 5..11 samples the smallest estimate (the
    least signal leaked into the residual: a fast oscillation or a sharp resonance spans few
    samples); ``robust``: by the median absolute deviation instead of the rms."""
    from scipy.signal import savgol_coeffs, savgol_filter
    best = np.inf
    for w in (5, 7, 9, 11):
        if w > len(x):
            break
        r = x - savgol_filter(x, w, 3)
        h = float(savgol_coeffs(w, 3)[w // 2])
        var = (1.4826 * np.median(np.abs(r - np.median(r)))) ** 2 if robust else np.mean(r ** 2)
        best = min(best, float(np.sqrt(var / (1 - h))))
    return best


def noise_level(data) -> float:
    """Measurement noise relative to the signal (mean over channels of sigma / rms)."""
    levels = []
    for d in data.channels.values():
        d = np.real(d)
        s = _removed_noise(d)
        if np.isfinite(s):
            levels.append(s / max(np.sqrt(np.mean(d ** 2)), 1e-300))
    return float(np.mean(levels)) if levels else 0.0


def _uncertain_default(model, data_dict):
    """Parameters of joint springs and dampers of the original model (the usual suspects)."""
    import sympy as sp

    from ...model.reader import model_from_dict
    desc = model_from_dict(copy.deepcopy(data_dict))
    names = set()
    for b in desc.bodies:
        for d in b.dofs:
            for e in (d.stiffness, d.damping):
                names |= {str(s) for s in sp.sympify(e).free_symbols}
    return [p for p in model.parameters if p in names and model.parameters[p] != 0]


class _Variants:
    """The superset model and its builds with the compile-time effects (centrifugal, coriolis)
    switched on: one model file and one compilation each. Builds run in the background, two
    at a time (each compilation is a subprocess), while the fits that need no rotation
    variant go on; :meth:`get` waits for the one it needs."""

    def __init__(self, superset: dict, folder: Path, name: str):
        self.superset, self.folder, self.name = superset, Path(folder), name
        self.futures, self.build_seconds = {}, 0.0
        self.pool = None

    def text(self, extra):
        from ...model.description import EFFECTS
        from ...model.writer import to_toml
        data = copy.deepcopy(self.superset)
        effects = set(data["effects"]) | set(extra)
        data["effects"] = [e for e in EFFECTS if e in effects]
        # named after its compile-time effects, so the same model reached from two files
        # (one hiding centrifugal, one hiding both) is one build
        data["name"] = self.name + "".join(f"_{e[:4]}" for e in COMPILED if e in effects)
        return data["name"], to_toml(data)

    def _build(self, path):
        from ...build import load
        t0 = time.perf_counter()
        model = load(path)
        return model, time.perf_counter() - t0

    def prepare(self, keys):
        """Start building the variants not yet started (in the order given)."""
        import hashlib
        from concurrent.futures import ThreadPoolExecutor
        for key in keys:
            key = frozenset(key)
            if key in self.futures:
                continue
            name, text = self.text(key)
            sub = self.folder / hashlib.sha256(text.encode()).hexdigest()[:16]
            sub.mkdir(parents=True, exist_ok=True)
            path = sub / f"{name}.toml"
            if not path.is_file() or path.read_text() != text:
                path.write_text(text)
            if self.pool is None:
                self.pool = ThreadPoolExecutor(max_workers=2)
            self.futures[key] = self.pool.submit(self._build, path)

    def get(self, extra=()):
        key = frozenset(extra)
        self.prepare([key])
        fut = self.futures[key]
        t0 = time.perf_counter()
        model, _ = fut.result()
        self.build_seconds += time.perf_counter() - t0   # time spent waiting for builds
        return model

    def close(self):
        """Cancel builds not started; one still compiling finishes into the cache (at
        interpreter exit Python waits for it)."""
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)


def _threaded_jacobian(fun, diff_step, lo, hi, pool):
    """A forward-difference Jacobian of ``fun`` for scipy's least_squares, its columns
    evaluated two at a time: the simulations run in C with the GIL released, so the two
    cores work at once. Steps as least_squares' own 2-point scheme (relative, reversed at an
    upper bound); f(x) is reused from the call least_squares made just before."""
    last = {}

    def f(z):
        r = fun(z)
        last["z"], last["r"] = z.copy(), r
        return r

    def jac(z):
        r0 = last["r"] if "z" in last and np.array_equal(last["z"], z) else fun(z)
        h = diff_step * np.where(z >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(z))
        h = np.where(z + h > hi, -np.abs(h), h)

        def column(j):
            zj = z.copy()
            zj[j] += h[j]
            return (fun(zj) - r0) / h[j]
        return np.column_stack(list(pool.map(column, range(len(z)))))
    return f, jac


class _Fit:
    """Least-squares fits of parameters and the measured coordinates' initial state."""

    def __init__(self, data, max_nfev):
        self.data, self.max_nfev = data, max_nfev
        self.n_res = sum(len(v) for v in data.channels.values())
        self.x_start = None      # initial state refined on the baseline
        self.inputs = measured_inputs(data)
        from concurrent.futures import ThreadPoolExecutor
        self.pool = ThreadPoolExecutor(max_workers=2)   # Jacobian columns, two at a time
        self.simulations = 0
        # relative finite-difference step of the (O(1)-scaled) fit variables: large enough that
        # integration error does not swamp the difference (a measured input, interpolated
        # linearly, kinks at every sample: with 1e-5 a cubic-spring fit stalled at 13x the noise)
        self.diff_step = 1e-3

    def indices(self, model):
        measured = [model.coordinates.index(c) for c in self.data.channels
                    if c in model.coordinates]
        return measured + [model.n + i for i in measured]

    def residual(self, model, params, linear, x0=None):
        """(stacked residual, channel samples) from x0 (default: the refined start)."""
        from ..channels import channels_from, stacked_residuals
        pv = model.param_vector(params)
        x = self.x_start if x0 is None else x0
        if len(self.indices(model)) < model.n * 2:   # unmeasured coordinates start at rest
            eq = np.concatenate([model.equilibrium(pv), np.zeros(model.n)])
            idx = self.indices(model)
            eq[idx] = x[idx]
            x = eq
        inputs = self.inputs
        self.simulations += 1
        sim, _ = channels_from(model, self.data, pv, inputs, linear, x)
        return stacked_residuals(sim, self.data), sim

    def close(self):
        self.pool.shutdown(wait=False)

    def start(self, model, params, linear):
        """The initial state from the data alone (a local quadratic through the first samples,
        model-independent: what the scans start from) and refined on the baseline
        (Gauss-Newton on the whole record, which a wrong model biases)."""
        from ..channels import simulate_channels
        _, res = simulate_channels(model, self.data, params, linear, fit_initial=False)
        self.x_data = np.concatenate([res.q[0], res.u[0]])
        sim, res = simulate_channels(model, self.data, params, linear, fit_initial=True)
        self.x_start = np.concatenate([res.q[0], res.u[0]])
        self.motion = res.q   # the baseline's coordinates: the size of unmeasured ones
        return sim

    def sq(self, model, params, linear, x0=None):
        with np.errstate(all="ignore"):
            try:
                r = self.residual(model, params, linear, x0)[0]
            except (InputError, ValueError, np.linalg.LinAlgError):
                return np.inf   # an unstable trial (e.g. a negative cubic spring)
        e = float(np.sum(r ** 2))
        return e if np.isfinite(e) else np.inf

    def run(self, model, names, fixed, linear, logs, scales):
        """Fit `names` (log scale for the uncertain parameters in `logs`, the others in units
        of their probe scale) and the measured initial state; returns (params, residual,
        channel samples, x0)."""
        from scipy.optimize import least_squares
        data = self.data
        fixed = dict(fixed)
        fresh = [n for n in names if n not in logs]
        if fresh:
            # the time-domain error is far from convex in a parameter that shifts a frequency:
            # start from the best point of a log-spaced scan (all new parameters together, in
            # units of their probe scales; both signs for a cubic spring)
            x_scan = self.x_data
            best_p, best_e = fixed, self.sq(model, fixed, linear, x_scan)
            e_start, changed = best_e, False
            signs = (1.0, -1.0) if any(n.startswith("k3_") for n in fresh) else (1.0,)
            # a parameter that shifts a frequency (cubic spring, gravity) has narrow basins:
            # 17 points over four decades; a damper or friction level only changes the decay,
            # whose error is smooth in it: 9 points
            shifts = any(n.startswith(("k3_", "g_")) for n in fresh)
            for sign in signs:
                for mult in np.logspace(-3, 1, 17 if shifts else 9):
                    trial = dict(fixed)
                    for n in fresh:
                        trial[n] = sign * mult * scales[n]
                    e = self.sq(model, trial, linear, x_scan)
                    changed |= bool(abs(e - e_start) > 1e-9 * e_start)
                    if e < best_e:
                        best_p, best_e = trial, e
            fixed = best_p
            if not changed:   # the new parameters do not touch the measured channels
                names = [n for n in names if n in logs]
                fresh = []
        idx = self.indices(model)
        # the initial state, refined again at the chosen start: the baseline's (a wrong model's)
        # estimate can leave the least squares in a worse local minimum
        tries = [self.x_start, self.x_data]
        try:
            from ..channels import simulate_channels
            with np.errstate(all="ignore"):
                _, res0 = simulate_channels(model, data, fixed, linear, fit_initial=True)
            tries.append(np.concatenate([res0.q[0], res0.u[0]]))
        except (InputError, ValueError, np.linalg.LinAlgError):
            pass
        x_start = min(tries, key=lambda x: self.sq(model, fixed, linear, x)).copy()
        n_p = len(names)
        # initial-state steps in units of the measured signal (positions) and of its rate:
        # a scale from the start value itself made the finite-difference step of a rate that
        # starts near zero fall below the integrator's tolerance (a useless Jacobian column)
        dt = float(data.x[1] - data.x[0])
        ic_scale = []
        for i in idx:
            sig = np.real(data.channels[model.coordinates[i % model.n]])
            ic_scale.append(max(np.std(sig) if i < model.n else np.std(np.gradient(sig, dt)),
                                1e-9))
        ic_scale = np.array(ic_scale)

        def unpack(z):
            p = dict(fixed)
            for n, v in zip(names, z, strict=False):
                p[n] = float(np.exp(min(v, 700.0))) if n in logs else float(v) * scales[n]
            x0 = x_start.copy()
            x0[idx] = x_start[idx] + z[n_p:] * ic_scale
            return p, x0

        def res(z):
            p, x0 = unpack(z)
            with np.errstate(all="ignore"):
                try:
                    r = self.residual(model, p, linear, x0)[0]
                except (InputError, ValueError, np.linalg.LinAlgError):
                    r = np.full(self.n_res, 1e3)
            return np.where(np.isfinite(r), r, 1e3)
        z0 = np.array([np.log(fixed[n]) if n in logs else fixed[n] / scales[n] for n in names] +
                      [0.0] * len(idx))
        lo = np.array([-np.inf if n in logs else _bounds(n)[0] for n in names] +
                      [-np.inf] * len(idx))
        hi = np.array([np.inf if n in logs else _bounds(n)[1] for n in names] +
                      [np.inf] * len(idx))
        z0 = np.clip(z0, lo, hi)
        kw = dict(max_nfev=self.max_nfev, method="trf", x_scale=1.0)
        if fresh and len(fresh) < len(names):
            # stage 1: the new parameters (and the initial state) alone, so an uncertain
            # stiffness cannot absorb (badly) what a missing effect explains; stage 2 frees all
            sel = [names.index(n) for n in fresh] + list(range(n_p, len(z0)))

            def res1(zs):
                z = z0.copy()
                z[sel] = zs
                return res(z)
            f1, j1 = _threaded_jacobian(res1, self.diff_step, lo[sel], hi[sel], self.pool)
            s1 = least_squares(f1, z0[sel], jac=j1, bounds=(lo[sel], hi[sel]), **kw)
            z0[sel] = s1.x
        if len(z0):
            f, j = _threaded_jacobian(res, self.diff_step, lo, hi, self.pool)
            sol = least_squares(f, z0, jac=j, bounds=(lo, hi), **kw)
            z = sol.x
        else:
            z = z0
        p, x0 = unpack(z)
        r, sim = self.residual(model, p, linear, x0)
        return p, r, sim, x0


class _FitFRF:
    """Least squares on frequency-domain data: the model's transfer functions (from its
    linearisation about the equilibrium) against the measured ones, real and imaginary parts,
    each channel scaled by its rms magnitude. There is no initial state to fit."""

    def __init__(self, data, max_nfev):
        self.data, self.max_nfev = data, max_nfev
        self.n_res = 2 * sum(len(v) for v in data.channels.values())
        self.simulations = 0

    def residual(self, model, params, linear=True, x0=None):
        from ..channels import model_frfs
        self.simulations += 1
        sim = model_frfs(model, self.data, params)
        parts = []
        for name, d in self.data.channels.items():
            sc = np.sqrt(np.mean(np.abs(d) ** 2)) or 1.0
            r = (sim[name] - d) / sc
            parts += [r.real, r.imag]
        return np.concatenate(parts), sim

    def start(self, model, params, linear):
        self.motion = None
        return None

    def close(self):
        pass

    def sq(self, model, params, linear, x0=None):
        with np.errstate(all="ignore"):
            try:
                r = self.residual(model, params)[0]
            except (InputError, ValueError, np.linalg.LinAlgError):
                return np.inf
        e = float(np.sum(r ** 2))
        return e if np.isfinite(e) else np.inf

    def run(self, model, names, fixed, linear, logs, scales):
        from scipy.optimize import least_squares
        fixed = dict(fixed)
        fresh = [n for n in names if n not in logs]
        if fresh:   # a resonance-shifting parameter has narrow basins: scan first
            best_p, best_e = fixed, self.sq(model, fixed, True)
            e_start, changed = best_e, False
            for sign in ((1.0, -1.0) if any(n.startswith("k3_") for n in fresh) else (1.0,)):
                for mult in np.logspace(-3, 1, 17):
                    trial = dict(fixed)
                    for n in fresh:
                        trial[n] = sign * mult * scales[n]
                    e = self.sq(model, trial, True)
                    changed |= bool(abs(e - e_start) > 1e-9 * e_start)
                    if e < best_e:
                        best_p, best_e = trial, e
            fixed = best_p
            if not changed:
                names = [n for n in names if n in logs]

        def unpack(z):
            p = dict(fixed)
            for n, v in zip(names, z, strict=False):
                p[n] = float(np.exp(min(v, 700.0))) if n in logs else float(v) * scales[n]
            return p

        def res(z):
            with np.errstate(all="ignore"):
                try:
                    r = self.residual(model, unpack(z))[0]
                except (InputError, ValueError, np.linalg.LinAlgError):
                    r = np.full(self.n_res, 1e3)
            return np.where(np.isfinite(r), r, 1e3)
        if names:
            z0 = np.array([np.log(fixed[n]) if n in logs else fixed[n] / scales[n]
                           for n in names])
            lo = np.array([-np.inf if n in logs else _bounds(n)[0] for n in names])
            hi = np.array([np.inf if n in logs else _bounds(n)[1] for n in names])
            z = least_squares(res, np.clip(z0, lo, hi), bounds=(lo, hi), method="trf",
                              diff_step=1e-6, max_nfev=self.max_nfev).x
        else:
            z = np.array([])
        p = unpack(z)
        r, sim = self.residual(model, p)
        return p, r, sim, None


def frf_noise_level(data) -> float:
    """Measurement noise of transfer functions relative to their rms magnitude, from what a
    smoothing filter along frequency removes from the real and imaginary parts -- by the median
    (a robust scale): a sharp resonance spans few samples, so near it the filter removes signal
    too, while most of the band is smooth."""
    levels = []
    for d in data.channels.values():
        sr, si = _removed_noise(d.real, robust=True), _removed_noise(d.imag, robust=True)
        if np.isfinite(sr) and np.isfinite(si):
            levels.append(np.sqrt(sr ** 2 + si ** 2) /
                          max(np.sqrt(np.mean(np.abs(d) ** 2)), 1e-300))
    return float(np.mean(levels)) if levels else 0.0


def diagnose(model_file, data_file, candidates=None, uncertain=None, pairs=True,
             max_nfev=40, cache_dir=None) -> Diagnosis:
    """Rank the candidate effects by how much they reduce the model-vs-data error.

    model_file: a model TOML file; data_file: a measurement CSV (or a
    :class:`~kanegen.measure.Measurement`); candidates: effects to try (default: every one
    in CANDIDATES the model lacks and that applies to it); uncertain: parameters refitted with
    every candidate (default: those of the joint springs and dampers; [] for none); pairs: try
    pairs when no single candidate closes the gap."""
    from ...runtime import single_blas_thread
    opened = []
    try:
        with single_blas_thread():
            return _diagnose(model_file, data_file, candidates, uncertain, pairs, max_nfev,
                             cache_dir, opened)
    finally:
        for v in opened:
            v.close()


def _diagnose(model_file, data_file, candidates, uncertain, pairs, max_nfev, cache_dir,
              opened):
    from ...build import cache_root
    from ...model.reader import read_model
    from ..compare import compare
    from ..files import Measurement, read_measurement
    t0 = time.perf_counter()
    model_file = Path(model_file)
    original = read_model_data(model_file)
    desc = read_model(model_file)   # full validation with file-named errors
    if isinstance(data_file, Measurement) and data_file.kind != "time":
        raise InputError(f"{data_file.source}: diagnose works on time-domain data "
                         "(t,<channel>,...)")
    for c in candidates or []:
        if c not in CANDIDATES:
            raise InputError(f"unknown candidate effect '{c}'{did_you_mean(c, CANDIDATES)}; "
                             f"candidates: {', '.join(CANDIDATES)}")
    # the user's own model is never compiled here: the superset with its new parameters at
    # zero is the same model
    has = set(desc.effects)
    notes = []
    cands = []
    rotating = has_prescribed_rotation(original)
    for c in (candidates or CANDIDATES):
        if c in has:
            continue
        if c == "gravity" and "g_fit" in original.get("parameters", {}):
            continue
        if c in COMPILED and not rotating:
            if candidates:
                notes.append(f"{c}: not applicable (the model has no prescribed rotation)")
            continue
        if c in ("viscous_damping", "coulomb_friction", "cubic_stiffness") and \
                not free_coordinates(original):
            continue
        cands.append(c)
    # one superset model with every parametric candidate at zero; compile-time effects as
    # variants of it
    superset, new_params = copy.deepcopy(original), {}
    from ...model.description import EFFECTS
    superset["effects"] = [e for e in EFFECTS if e in desc.effects]
    for eff in cands:
        if eff in PARAMETRIC:
            superset, added = add_effect(superset, eff)
            new_params[eff] = added
    variants = _Variants(superset, Path(cache_dir) if cache_dir else cache_root() / "diagnose",
                         f"{original['name']}_diagnose")
    opened.append(variants)
    # the base build first; the rotation variants build in the background meanwhile -- with
    # both rotation terms missing also their pair (they come together in a rotating frame)
    rot = [c for c in cands if c in COMPILED]
    variants.prepare([()] + [(c,) for c in rot] + ([tuple(rot)] if pairs and len(rot) == 2
                                                    else []))
    model = variants.get()
    data = data_file if isinstance(data_file, Measurement) else read_measurement(data_file,
                                                                                 model)
    frequency = data.kind == "frequency"
    if frequency:
        # a transfer function is a property of the linearised model: effects without a linear
        # part cannot show in it
        dropped = [c for c in cands if c in NONLINEAR]
        if dropped:
            notes.append(f"{', '.join(dropped)}: not identifiable from frequency-domain data "
                         "(a transfer function is the linearised model's)")
        cands = [c for c in cands if c not in NONLINEAR]
    linear_base = "large_motion" not in has
    uncertain = _uncertain_default(model, original) if uncertain is None else list(uncertain)
    for u in uncertain:
        if u not in model.parameters:
            raise InputError(f"uncertain parameter '{u}' is not a parameter of "
                             f"{model_file}{did_you_mean(u, model.parameters)}")
    p0 = {k: 0.0 for eff in new_params.values() for k in eff}
    base_p = {**{k: model.parameters[k] for k in uncertain}, **p0}
    fitter = _FitFRF(data, max_nfev) if frequency else _Fit(data, max_nfev)
    opened.append(fitter)
    baseline = compare(model, data, params=base_p, linear=linear_base)
    notes += baseline.warnings    # a unit mistake explains more than any missing effect
    fitter.start(model, base_p, linear_base)
    e0 = baseline.error
    nl = frf_noise_level(data) if frequency else noise_level(data)
    floor = 1.5 * nl + 1e-3
    logs = set(uncertain)
    lin0 = model.linearize(p=base_p)
    scales = {n: _probe_scale(n, model, data, fitter.motion, lin0)
              for eff in new_params.values() for n in eff}

    def shift_of(p):
        return max([abs(p[k] / base_p[k] - 1) for k in uncertain if base_p[k]] or [0.0])

    active = {e: list(v) for e, v in new_params.items()}   # the parameters each effect fits
    located = {}                                            # effect -> sentence on where

    def run(effects):
        effects = list(effects)
        names = [n for e in effects for n in active.get(e, [])] + uncertain
        # friction and cubic springs keep small-motion kinematics (the laws are simulated in
        # full either way); only large_motion asks for the nonlinear equations
        linear = linear_base and "large_motion" not in effects
        m = variants.get(tuple(e for e in effects if e in COMPILED))
        p, r, sim, x0 = fitter.run(m, names, base_p, linear, logs, scales)
        e = _mean_error(r, data)
        own = [n for e_ in effects for n in active.get(e_, [])]
        # a parametric effect fitted to ~0 explains nothing itself (what it gains comes from
        # the refit)
        negligible = any(active.get(e_) and all(abs(p[n]) < NEGLIGIBLE * scales[n]
                                                for n in active[e_])
                         for e_ in effects)
        return Candidate("+".join(effects), e, e0 / max(e, 1e-300), {k: p[k] for k in own}, "",
                         {c: float(np.sqrt(np.mean(np.abs(sim[c] - d) ** 2)) /
                                   max(np.sqrt(np.mean(np.abs(d) ** 2)), 1e-300))
                          for c, d in data.channels.items()},
                         {k: p[k] for k in uncertain}, shift_of(p), negligible, x0=x0,
                         model=sim)

    if "large_motion" in cands and candidates is None and not frequency:
        # the nonlinear equations of a large, stiff model can cost seconds a simulation and a
        # fit needs hundreds: estimate from a short stretch, and leave it out if too slow
        cost = _nonlinear_cost(model, data, base_p, fitter.x_start)
        if cost > MAX_SIMULATION_SECONDS:
            cands.remove("large_motion")
            notes.append(f"large_motion: not tried -- one simulation with the nonlinear "
                         f"equations takes about {cost:.0f} s here ({model.n} DOF) and a fit "
                         "needs hundreds; name it in the candidates to try it anyway")
    refit, results, tried_pairs = {}, [], False
    if e0 <= floor:
        notes.append("the baseline error is already at the noise level: no candidate can "
                     "improve it beyond what the noise allows, so none was fitted")
    else:
        ref_p, ref_x = dict(base_p), None   # where the per-coordinate effects are screened
        if uncertain:
            p_r, r_r, _, x_r = fitter.run(model, uncertain, base_p, linear_base, logs, scales)
            refit = {"error": _mean_error(r_r, data),
                     "parameters": {k: p_r[k] for k in uncertain}, "shift": shift_of(p_r)}
            ref_p, ref_x = dict(p_r), x_r
        for eff in sorted(cands, key=lambda e: e in COMPILED):   # their builds overlap
            every = list(new_params.get(eff, {}))
            if eff in PER_DOF and len(every) > 1 and not frequency:
                # where does it act? first-order gains of each coordinate's parameter, then a
                # fit at the telling ones; at every coordinate only if that falls short
                linear = linear_base
                active[eff], located[eff], top = _screen(fitter, model, every, ref_p, ref_x,
                                                          linear, scales, uncertain,
                                                          fitter.pool)
                cand = run([eff])
                # at every coordinate too when the telling ones fall short -- unless the effect
                # explains next to nothing anywhere
                if cand.error > floor and top > 0.02 and \
                        len(active[eff]) < len(every) <= 4 * MAX_LOCAL:
                    subset = active[eff]
                    active[eff] = every
                    full = run([eff])
                    if _rank(full, floor) < _rank(cand, floor):
                        cand = full
                    else:
                        active[eff] = subset
                _drop_negligible(cand, eff, scales)
                results.append(cand)
            else:
                results.append(run([eff]))
        results.sort(key=lambda c: _rank(c, floor))
        best = results[0] if results else None
        refit_closes = bool(refit) and refit["error"] <= floor
        if pairs and best and len(results) >= 2 and (best.error > floor or (
                best.shift > REFIT_SHIFT and not refit_closes)):
            # the second effect of a pair may do nothing alone (centrifugal without Coriolis
            # terms): pair the best single with every other candidate -- its physical partner
            # first -- and the next best among themselves; stop at a pair that closes the gap
            tried_pairs = True
            ranked = [c.effect for c in results]
            partner = {"centrifugal": "coriolis", "coriolis": "centrifugal"}
            others = sorted(ranked[1:], key=lambda e: e != partner.get(ranked[0]))
            combos = [(ranked[0], e) for e in others]
            combos += [c for c in itertools.combinations(ranked[1:3], 2) if c not in combos]
            variants.prepare([tuple(e for e in c if e in COMPILED) for c in combos[:2]])
            for combo in combos:
                cand = run(combo)
                results.append(cand)
                if cand.negligible:
                    continue    # one of the two fitted to ~0: not a pair that closes the gap
                if cand.error <= floor and cand.shift <= REFIT_SHIFT:
                    notes.append(f"pairs: stopped after {combos.index(combo) + 1} of "
                                 f"{len(combos)}, {cand.effect} closes the gap")
                    break
            results.sort(key=lambda c: _rank(c, floor))
    features = ({"channel": max(baseline.per_channel, key=lambda c: baseline.per_channel[c][
        "rms_residual"])} if frequency else _features(data, baseline))
    if not frequency and data.inputs:
        # a forced response: how what the model cannot fit (after the refit) scales with the
        # motion tells a nonlinear force from a wrong parameter
        features["forced"] = True
        features["residual_exponent"] = _amplitude_exponent(
            r_r if refit else stacked_residuals(baseline.model, data), data)
    def without(cand, keep):
        """The channels of the model with only the effects ``keep`` of a candidate, at the
        model's own values of the uncertain parameters (what the missing one must explain)."""
        params = dict(base_p)
        params.update({k: v for k, v in cand.parameters.items()
                       if any(k in new_params.get(e, {}) for e in keep)})
        linear = linear_base and "large_motion" not in keep
        try:
            m = variants.get(tuple(e for e in keep if e in COMPILED))
            return fitter.residual(m, params, linear, cand.x0)[1]
        except (InputError, ValueError, np.linalg.LinAlgError):
            return None
    for c in results:
        c.evidence = _evidence(c, features, e0, data=data, baseline=baseline, variants=variants,
                               base_p=base_p, without=without)
        where = []
        for e in c.effect.split("+"):
            if e in located:
                at = [n[len(PER_DOF[e]):] for n in c.parameters if n.startswith(PER_DOF[e])]
                where.append(f"located at {', '.join(at)} ({located[e]})")
        if where:
            c.evidence = "; ".join(where + [c.evidence])
    best = results[0] if results else None
    if e0 <= floor:
        verdict, adequate = "adequate: the error is at the noise level", True
    elif refit and refit["error"] <= floor and not (
            best and best.error <= floor and best.shift <= REFIT_SHIFT < refit["shift"]) and \
            (not best or refit["error"] <= 1.2 * best.error):
        verdict, adequate = "refit: parameters are off, no effect is missing", False
    elif best and best.error <= max(floor, 0.34 * e0):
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
        adequate = False
    else:
        verdict = ("unexplained: no candidate" + (" or pair" if tried_pairs else "") +
                   " brings the error near the noise level")
        adequate = False
    return Diagnosis({"error": e0, "per_channel": baseline.per_channel},
                     baseline.failures, results, adequate, verdict, nl, refit,
                     time.perf_counter() - t0, str(model_file), original,
                     notes=notes, tried_pairs=tried_pairs, floor=floor,
                     build_seconds=variants.build_seconds, simulations=fitter.simulations,
                     comparison=baseline, measurement=data)


def _screen(fitter, model, names, ref_p, ref_x, linear, scales, uncertain, pool):
    """The coordinates where a per-coordinate effect tells most (a score test): at the refit of
    the uncertain parameters (``ref_p``, ``ref_x``), the share of its residual that a small
    step of each candidate parameter (1 % of its probe scale) explains to first order, beyond
    what the uncertain parameters can (its Jacobian column is projected off theirs): a spring
    that only stiffens a joint at the operating point is a refit, not a located effect. One
    simulation a parameter, two at a time. Keeps those within a tenth of the best (at most
    MAX_LOCAL); returns (names kept, a sentence on the shares, the largest share)."""
    r0 = fitter.residual(model, ref_p, linear, ref_x)[0]
    rr = float(r0 @ r0) or 1.0

    def column(item):
        n, step = item
        try:
            with np.errstate(all="ignore"):
                r = fitter.residual(model, {**ref_p, n: ref_p[n] + step}, linear, ref_x)[0]
        except (InputError, ValueError, np.linalg.LinAlgError):
            return None
        col = (r - r0) / step
        return col if np.all(np.isfinite(col)) else None
    steps = [(u, 0.01 * ref_p[u]) for u in uncertain if ref_p[u]] + \
        [(n, 0.01 * scales[n]) for n in names]
    cols = list(pool.map(column, steps))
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
        ok = jj > 0 and np.isfinite(a) and not (a < 0 and _bounds(n)[0] >= 0)
        gains[n] = float(J @ r0) ** 2 / (jj * rr) if ok else 0.0   # a negative damper: none
    order = sorted(names, key=lambda n: -gains[n])
    top = gains[order[0]]
    keep = [n for n in order if top > 0 and gains[n] >= 0.1 * top][:MAX_LOCAL] or order[:1]
    coord = lambda n: n.split("_", 1)[1]   # noqa: E731
    shown = ", ".join(f"{coord(n)} {100 * gains[n]:.0f} %" for n in order[:4])
    beyond = " beyond a refit" if JU else ""
    shares = (f"share of the residual a small amount of it explains{beyond}, of {len(names)} "
              f"coordinates: {shown}")
    return keep, shares, top


MAX_SIMULATION_SECONDS = 2.0   # a candidate whose simulations cost more is left out by default


def _nonlinear_cost(model, data, params, x0):
    """Seconds one simulation of the record with the nonlinear equations takes, from a
    twentieth of it (at least 20 samples)."""
    from ...inputs import SampledInputs
    from ...simulation import integrate
    k = min(len(data.x), max(20, len(data.x) // 20))
    t = data.x[:k]
    inputs = SampledInputs(t, {n: v[:k] for n, v in data.inputs.items()}) if data.inputs \
        else None
    t0 = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            integrate(model, t, x0, model.param_vector(params), inputs, linear=False)
    except (InputError, ValueError, np.linalg.LinAlgError):
        return 0.0   # it fails fast: the fit will say so
    return (time.perf_counter() - t0) * len(data.x) / k


def _drop_negligible(cand, effect, scales):
    """A per-coordinate effect's parameters fitted to ~0 (below NEGLIGIBLE of their probe
    scale) explain nothing: they leave the candidate (its largest one always stays), so the
    reported and applied effect sits only where it acts."""
    own = [n for n in cand.parameters if n.startswith(PER_DOF[effect])]
    if len(own) < 2:
        return
    big = max(own, key=lambda n: abs(cand.parameters[n]) / scales[n])
    for n in own:
        if n != big and abs(cand.parameters[n]) < NEGLIGIBLE * scales[n]:
            del cand.parameters[n]


def _rank(c, floor):
    """Sort key: candidates at the noise level first, among them those that keep the model's
    own parameter values, then those with fewer fitted parameters of their own (a pendulum's
    large motion needs none; a softening cubic spring, its leading term, needs one), then by
    error."""
    within = c.error <= floor
    return (not within, within and c.shift > REFIT_SHIFT, c.negligible,
            len(c.parameters) if within else 0, c.error)


def _mean_error(r, data):
    """Mean over channels of the NRMSE, from a stacked residual (time: one block a channel;
    frequency: real then imaginary block a channel)."""
    n = len(next(iter(data.channels.values())))
    parts = r.reshape(len(data.channels), -1)
    return float(np.mean(np.sqrt(np.sum(parts ** 2, axis=1) / n)))


def _probe_scale(name, model, data, motion, lin):
    """Typical size of a candidate parameter from the model's own linear dynamics: critical
    damping 2 sqrt(k m), a Coulomb level of k q_rms, a cubic spring doubling k at q_rms. q_rms:
    the coordinate's measured rms, or for an unmeasured one the rms of its motion in the
    baseline simulation (``motion``, samples x n) -- about its rest value for the cubic spring
    (which acts on the deflection from rest), about its mean for the friction level; ``motion``
    is None for frequency data. ``lin``: the model's linearisation."""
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
        ref = model.rest_position()[i] if prefix == "k3" else np.mean(qi)
        q_rms = float(np.sqrt(np.mean((qi - ref) ** 2)))
    else:
        q_rms = 0.1
    q_rms = max(q_rms, 1e-9)
    scale = {"c": 2 * np.sqrt(k_i * m_i), "Fc": k_i * q_rms, "k3": k_i / q_rms ** 2}.get(
        prefix, 1.0)
    if name == "g_fit":
        scale = 9.81
    return scale


# ----------------------------------------------------------------------------------------
# evidence from the residual
# ----------------------------------------------------------------------------------------
def _amplitude_exponent(r, data, windows=10):
    """Slope of log(residual rms) against log(response rms) over windows of the record, in
    the channel with the largest residual (stacked, data-rms scaled residual ``r``): 1 for an
    error proportional to the motion (a wrong parameter of a linear model), about 3 for a
    cubic spring, below 1 for a force of fixed size (friction)."""
    parts = r.reshape(len(data.channels), -1)
    k = int(np.argmax(np.sum(parts ** 2, axis=1)))
    d = np.real(list(data.channels.values())[k])
    d = d - np.mean(d)
    res = parts[k]
    edges = np.linspace(0, len(d), windows + 1).astype(int)
    spans = list(zip(edges[:-1], edges[1:], strict=True))
    amp = np.array([np.sqrt(np.mean(d[a:b] ** 2)) for a, b in spans])
    err = np.array([np.sqrt(np.mean(res[a:b] ** 2)) for a, b in spans])
    ok = (amp > 0) & (err > 0)
    if ok.sum() < 3 or np.ptp(np.log(amp[ok])) < 0.3:   # no range of amplitudes to judge by
        return None
    return float(np.polyfit(np.log(amp[ok]), np.log(err[ok]), 1)[0])


def _features(data, baseline):
    out = {}
    # the channel with the largest residual carries the evidence
    name = max(baseline.per_channel, key=lambda c: baseline.per_channel[c]["rms_residual"])
    out["channel"] = name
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

    def irregular(p):   # beating or several modes: zero crossings do not give a period
        return len(p) >= 2 and np.std(p) > 0.25 * np.mean(p)
    if irregular(pd) or irregular(pm):
        pd = pm = np.array([])
    if len(pd) < 2 or len(pm) < 2:   # few cycles: the dominant spectral peaks instead
        fd, fm = spectral_peaks(d, t, count=1), spectral_peaks(m, t, count=1)
        if fd and fm:
            out["period_ratio"] = float(fm[0] / fd[0])
    if len(pd) >= 2 and len(pm) >= 2:
        out["period_ratio"] = float(np.mean(pd) / np.mean(pm))
        # does the data's period change as its amplitude decays? (first vs last third)
        k = max(1, len(pd) // 3)
        out["period_drift"] = float(np.mean(pd[-k:]) / np.mean(pd[:k]) - 1)
    return out


def spectral_peaks(x, t, rel=0.2, count=4):
    """Frequencies (Hz) of the strongest peaks of a record's spectrum (Hann window, zero
    padded, peak position by a parabola through the log magnitudes); peaks closer than the
    record's resolution 1/T are merged."""
    x = np.asarray(np.real(x), dtype=float)
    x = x - np.mean(x)
    dt = float(t[1] - t[0])
    T = dt * len(x)
    nfft = 16 * (1 << int(np.ceil(np.log2(len(x)))))
    X = np.abs(np.fft.rfft(x * np.hanning(len(x)), nfft))
    f = np.fft.rfftfreq(nfft, dt)
    if not np.any(X > 0):
        return []
    top = X.max()
    cand = [i for i in range(1, len(X) - 1) if X[i] >= X[i - 1] and X[i] > X[i + 1]
            and X[i] >= rel * top and f[i] >= 1.0 / T]
    cand.sort(key=lambda i: -X[i])
    chosen = []
    for i in cand:
        if all(abs(f[i] - f[j]) > 1.0 / T for j in chosen):
            chosen.append(i)
        if len(chosen) == count:
            break
    out = []
    for i in chosen:
        a, b, c = np.log(X[i - 1:i + 2] + 1e-300)
        den = a - 2 * b + c
        off = 0.5 * (a - c) / den if den != 0 else 0.0
        out.append(float(f[i] + np.clip(off, -1, 1) * (f[1] - f[0])))
    return sorted(out)


def spin_rates(model, params, times):
    """The largest prescribed rotation rate (rad/s) of any body at each time: the angular
    velocity of the frames when the coordinates rest at the equilibrium."""
    pv = model.param_vector(params)
    q = model.equilibrium(pv)
    return np.array([float(np.max(np.linalg.norm(
        model.body_states(q, np.zeros(model.n), None, tk, pv)["angular_velocity"], axis=1)))
        for tk in times])


def _hz(fs):
    return ", ".join(f"{f:.3f}" for f in fs) + " Hz"


def _steady_part(spin, t):
    """Samples at (nearly) the top spin rate, or the last third of the record."""
    sel = spin >= 0.9 * spin.max() if spin.max() > 0 else np.ones(len(t), bool)
    if sel.sum() < len(t) // 4:
        sel = t >= t[0] + 2 * (t[-1] - t[0]) / 3
    return sel


def _gap(fd, fr):
    """Mean relative offset (%) of each measured peak's nearest reference peak."""
    return float(np.mean([100 * (min(fr, key=lambda b: abs(b - a)) / a - 1) for a in fd]))


def frf_peaks(mag, f, rel=0.1, count=4):
    """Frequencies (Hz) of the resonance peaks of a transfer-function magnitude: local maxima
    higher and more prominent than ``rel`` of the largest, by a parabola through the log
    magnitudes."""
    from scipy.signal import find_peaks
    mag = np.asarray(np.abs(mag), dtype=float)
    if len(mag) < 3 or not np.any(mag > 0):
        return []
    # prominence, not height alone: measurement noise makes small local maxima everywhere
    idx, props = find_peaks(mag, height=rel * mag.max(), prominence=rel * mag.max())
    idx = sorted(sorted(idx, key=lambda i: -mag[i])[:count])
    out = []
    for i in idx:
        a, b, c_ = np.log(mag[i - 1:i + 2] + 1e-300)
        den = a - 2 * b + c_
        off = float(np.clip(0.5 * (a - c_) / den, -1, 1)) if den != 0 else 0.0
        h = f[i + 1] - f[i] if off > 0 else f[i] - f[i - 1]
        out.append(float(f[i] + off * h))
    return out


def _rotation_evidence(c, data, baseline, variants, base_p, channel, without):
    """Sentences on the resonances in a rotating frame: the measured spectrum against the
    model without the effect (the baseline, or for a pair the other effect's fitted single)."""
    parts = []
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
    if "centrifugal" in effects:
        ref, who = reference("centrifugal")
        fd, fr = peaks(d[steady], t[steady]), peaks(ref[steady], t[steady])
        if fd and fr:
            gap = _gap(fd, fr)
            sentence = (f"resonances sit {'high' if gap > 0 else 'low'}: {who} has "
                        f"{_hz(fr)}, the measurement {_hz(fd)} ({gap:+.1f} %) at the spin rate "
                        f"{W:.2f} rad/s")
            early = (spin > 0.05 * spin.max()) & (spin <= 0.7 * spin.max()) & ~steady
            if early.sum() >= len(t) // 10:
                ad, ar = peaks(d[early], t[early]), peaks(ref[early], t[early])
                if ad and ar:
                    g0 = _gap(ad, ar)
                    w0 = float(np.mean(spin[early]))
                    grows = abs(gap) > abs(g0)
                    sentence += (f"; {g0:+.1f} % at {w0:.2f} rad/s earlier in the record: the "
                                 f"gap {'grows' if grows else 'does not grow'} with the spin "
                                 "rate")
            parts.append(sentence)
    if "coriolis" in effects:
        ref, who = reference("coriolis")
        fd, fr = peaks(d[steady], t[steady]), peaks(ref[steady], t[steady])
        if len(fd) > len(fr) and len(fd) >= 2:
            gaps = np.diff(fd)
            k = int(np.argmax(gaps))
            parts.append(f"mode pairs split in the rotating frame: the measurement has peaks at "
                         f"{_hz(fd)} where {who} has {_hz(fr)}; split {gaps[k]:.3f} Hz, twice "
                         f"the spin rate {2 * W / (2 * np.pi):.3f} Hz")
        elif fd and fr:
            parts.append(f"no mode split beyond {who}'s: measured peaks {_hz(fd)}, model "
                         f"{_hz(fr)}")
    return parts


def _evidence(c, f, e0, data=None, baseline=None, variants=None, base_p=None, without=None):
    gain = f"error {e0:.3f} -> {c.error:.3f}"
    decay_d, decay_m = f.get("decay_data"), f.get("decay_model")
    drift = f.get("period_drift")
    if f.get("forced"):   # a forced response has no free decay to read envelopes from
        decay_d = decay_m = drift = None
    ratio = f.get("period_ratio")
    expo = f.get("amplitude_exponent", 0.0)
    effects = c.effect.split("+")
    parts = []
    if data is not None and data.kind == "frequency":
        ch = f["channel"]
        fd, fm = frf_peaks(data.channels[ch], data.x), frf_peaks(baseline.model[ch], data.x)
        if "viscous_damping" in effects and fd and fm:
            hd, hm = np.max(np.abs(data.channels[ch])), np.max(np.abs(baseline.model[ch]))
            parts.append(f"the measured resonance peak is {hd / hm:.3g} x the model's height: "
                         f"{'more' if hd < hm else 'less'} damping")
        if "gravity" in effects and fd and fm:
            gap = _gap(fd, fm)   # > 0: the model's resonances sit above the measured ones
            parts.append(f"the model's resonances {_hz(fm)} sit {gap:+.1f} % off the measured "
                         f"{_hz(fd)}" + (": a restoring force the model lacks" if gap < 0
                                          else ""))
    elif "viscous_damping" in effects and decay_d is not None and decay_m is not None:
        if decay_d < 1:
            parts.append(f"the measured oscillation decays to {decay_d:.2f} of its first peak, "
                         f"the model's to {decay_m:.2f}; envelope {f.get('envelope', 'n/a')}")
        else:
            parts.append("the measured oscillation does not decay")
    if "coulomb_friction" in effects and (decay_d or 1) < 1:
        env = f.get("envelope", "n/a")
        parts.append(f"decay envelope is {env}" + (", not exponential" if env == "linear"
                                                   else ""))
    expo_r = f.get("residual_exponent")
    if f.get("forced") and expo_r is not None and any(
            e in effects for e in ("cubic_stiffness", "coulomb_friction", "large_motion")):
        after = ", after the refit" if c.refitted else ""
        if expo_r > 1.3:
            parts.append(f"the residual grows faster than the response (exponent {expo_r:.2f} "
                         f"against the window amplitude{after}): a force not proportional to "
                         "the motion" + (", a stiffness that grows with amplitude"
                                         if "cubic_stiffness" in effects else
                                         " -- not the fixed-size force friction gives"
                                         if effects == ["coulomb_friction"] else ""))
        elif expo_r < 0.7:
            parts.append(f"the residual is relatively largest where the response is small "
                         f"(exponent {expo_r:.2f}{after}): a force of fixed size, as friction "
                         "gives" + (" -- not a cubic spring, which grows with amplitude"
                                    if effects == ["cubic_stiffness"] else ""))
        else:
            parts.append(f"the residual scales with the response (exponent {expo_r:.2f}): "
                         "no amplitude dependence seen")
    if "cubic_stiffness" in effects and drift is not None:
        parts.append(f"oscillation period changes by {100 * drift:+.1f} % as the amplitude "
                     "decays" + (": the frequency depends on amplitude" if abs(drift) > 0.01
                                 else " (no amplitude dependence seen)"))
    if "large_motion" in effects:
        bits = []
        if expo > 1.3:
            bits.append(f"error grows with amplitude (exponent {expo:.2f})")
        if ratio is not None:
            bits.append(f"the measured period is {ratio:.3f} x the model's" +
                        (" (it lengthens at large amplitude)" if ratio > 1.005 else
                         " (it shortens at large amplitude)" if ratio < 0.995 else ""))
        if drift is not None and abs(drift) > 0.005:
            bits.append(f"the measured period changes by {100 * drift:+.1f} % as the motion "
                        "decays")
        parts.append(" and ".join(bits) or "no amplitude signature in the residual")
    if "gravity" in effects and ratio is not None:
        parts.append(f"the measured period is {ratio:.3f} x the model's" +
                     (" at every amplitude" if drift is not None and abs(drift) < 0.01
                      else "") +
                     (": a missing restoring force" if ratio < 1 else ""))
    if c.negligible:
        parts.append("its fitted value is negligible: the gain is not its own (it comes from "
                     "the refit)")
    if any(e in COMPILED for e in effects) and data is not None:
        parts += _rotation_evidence(c, data, baseline, variants, base_p, f["channel"],
                                    without)
    return "; ".join(parts + [gain])


def with_effects(data: dict, effects, values=None, coordinates=None) -> tuple:
    """A model dictionary with ``effects`` added and parameter ``values`` set; returns
    (data, names of the new parameters). ``coordinates``: effect -> coordinates it is limited
    to (per-coordinate effects; default all). Friction and cubic springs added to a
    small-motion model (no large_motion) keep it one: it is simulated with its joint laws in
    full, as diagnose simulated it."""
    data = copy.deepcopy(data)
    new = []
    for eff in effects:
        data, added = add_effect(data, eff, coordinates=(coordinates or {}).get(eff))
        new += list(added)
    params = data.setdefault("parameters", {})
    for k, v in (values or {}).items():
        if k not in params:
            known = list(new) + [n for n in params if n not in new]
            raise InputError(f"--param {k}: not a parameter of the model with "
                             f"{'+'.join(effects)}{did_you_mean(k, known)}; new parameters: "
                             f"{', '.join(new) or 'none'}")
        entry = params[k]
        if isinstance(entry, dict):
            entry["value"] = float(v)
        else:
            params[k] = float(v)
    return data, new


def write_model(data: dict, out_path, header="", overwrite=False, protect=()) -> Path:
    """Write a model dictionary as a new TOML file and check it reads back as a valid model.
    Refuses to overwrite an existing file (and always the files in ``protect``, the user's
    own model, unless ``overwrite``)."""
    from ...model.reader import read_model
    from ...model.writer import to_toml
    out_path = Path(out_path)
    for pth in protect:
        if out_path.resolve() == Path(pth).resolve() and not overwrite:
            raise InputError(f"{out_path}: refusing to overwrite the model file itself "
                             "(choose another output, or pass --force)")
    if out_path.exists() and not overwrite:
        raise InputError(f"{out_path} exists; choose another name (-o/--out) or pass --force")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    text = "".join(f"# {line}\n" for line in header.splitlines()) + to_toml(data)
    tmp = out_path.with_name(out_path.name + ".tmp")
    tmp.write_text(text)
    try:
        read_model(tmp)   # it must be a valid model
    except Exception:
        tmp.unlink()
        raise
    tmp.replace(out_path)
    return out_path


def apply_candidate(diagnosis: Diagnosis, out_path, index=0, overwrite=False) -> Path:
    """Write a new model file with candidate ``index`` (default: the best) added and its fitted
    values (and the refitted uncertain parameters) as defaults. Never overwrites a file unless
    ``overwrite``; the user's model file is only read."""
    if not diagnosis.candidates:
        raise InputError("no candidate to apply (" + ("the model is adequate: nothing was "
                                                      "fitted" if diagnosis.adequate else
                                                      "the model already has every candidate "
                                                      "effect") + ")")
    cand = diagnosis.candidates[index]
    effects = cand.effect.split("+")
    # a per-coordinate effect goes where it was fitted (screened to its telling coordinates)
    where = {e: [n[len(PER_DOF[e]):] for n in cand.parameters if n.startswith(PER_DOF[e])]
             for e in effects if e in PER_DOF}
    data, _ = with_effects(diagnosis.model_data, effects, {**cand.refitted, **cand.parameters},
                           coordinates=where)
    header = (f"{Path(diagnosis.model_file).name} + {cand.effect}, fitted by kanegen diagnose "
              f"(error {diagnosis.baseline['error']:.4g} -> {cand.error:.4g})")
    return write_model(data, out_path, header, overwrite, protect=[diagnosis.model_file])


def add_effect_to_file(model_file, effects, values=None, out_path=None, overwrite=False,
                       build=True):
    """``kanegen add-effect``: a new model file with ``effects`` (names, or one 'a+b') added and
    parameter ``values`` set; built through the ordinary path when ``build``. Returns
    (path, new parameter names, compiled model or None)."""
    model_file = Path(model_file)
    from ...model.reader import read_model
    desc = read_model(model_file)
    if isinstance(effects, str):
        effects = effects.split("+")
    for e in effects:
        if e not in CANDIDATES:
            raise InputError(f"unknown effect '{e}'{did_you_mean(e, CANDIDATES)}; effects: "
                             f"{', '.join(CANDIDATES)}")
        if e in desc.effects:
            raise InputError(f"{model_file}: the model already has '{e}' (effects = "
                             f"{list(desc.effects)})")
    original = read_model_data(model_file)
    data, new = with_effects(original, effects, values)
    # by default beside the user (the current folder), never into the installed package
    out = Path(out_path) if out_path else Path.cwd() / f"{model_file.stem}_{'_'.join(effects)}.toml"
    header = f"{model_file.name} + {'+'.join(effects)} (kanegen add-effect)"
    write_model(data, out, header, overwrite, protect=[model_file])
    model = None
    if build:
        from ...build import load
        model = load(out)
    return out, new, model


def write_report(diagnosis: Diagnosis, folder, fixed_model_file=None, index=0) -> Path:
    """A before/after report in ``folder``: report.md, overlay.png (measurement, the model,
    the model with the candidate) and errors.png (error per channel before and after). The
    'after' numbers are those of ``compare`` on the written model file when one is given (an
    independent check that the file reproduces the fit), else the candidate's own."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    d = diagnosis
    cand = d.candidates[index] if d.candidates else None
    after, label = None, ""
    if cand is not None:
        after, label = cand.model, f"with {cand.effect}"
        after_err = dict(cand.per_channel)
        after_total = cand.error
    if fixed_model_file is not None and cand is not None:
        from ...build import load
        from ..compare import compare
        cmp = compare(load(fixed_model_file), d.measurement)
        after, after_err, after_total = cmp.model, {k: v["error"] for k, v in
                                                     cmp.per_channel.items()}, cmp.error
        label = f"{Path(fixed_model_file).name}"
    d.plot(folder / "overlay.png", after=after, after_label=label)
    _plot_errors(d, folder / "errors.png", after_err if cand else None, label)
    lines = [f"# {Path(d.model_file).name} against {Path(d.measurement.source).name}", "",
             f"Verdict: **{d.verdict}**", "",
             f"Noise level estimated from the data: {d.noise_level:.4f} (NRMSE); the model "
             f"counts as adequate below {d.floor:.4f}.", ""]
    lines += ["| channel | error before | error after |", "|---|---|---|"]
    for ch, v in d.baseline["per_channel"].items():
        a = f"{after_err[ch]:.4f}" if cand else "-"
        lines.append(f"| {ch} | {v['error']:.4f} | {a} |")
    lines.append(f"| **mean** | **{d.baseline['error']:.4f}** | "
                 f"**{after_total:.4f}** |" if cand else f"| **mean** | "
                 f"**{d.baseline['error']:.4f}** | - |")
    lines += ["", "![measurement, model before and after](overlay.png)", "",
              "![error per channel before and after](errors.png)", ""]
    if cand is not None:
        lines += [f"The model was changed by adding **{cand.effect}**" +
                  (f", written to `{Path(fixed_model_file).name}`" if fixed_model_file else "") +
                  ", fitted values: " + (", ".join(f"`{k}` = {v:.6g}" for k, v in
                                                    {**cand.parameters,
                                                     **cand.refitted}.items()) or "none") + ".",
                  "", f"Evidence: {cand.evidence}.", ""]
    if d.candidates:
        lines += ["## All candidates", "", "| effect | error | improvement | parameters | "
                  "evidence |", "|---|---|---|---|---|"]
        for c in d.candidates:
            lines.append(f"| {c.effect} | {c.error:.4f} | x{c.improvement:.1f} | "
                         f"{_fmt(c.parameters)} | {c.evidence} |")
        lines.append("")
    if d.refit:
        lines += [f"Refit of the uncertain parameters alone: error {d.refit['error']:.4f}, "
                  f"{_fmt(d.refit['parameters'])}.", ""]
    lines += [f"note: {n}" for n in d.notes]
    lines.append(f"\n({d.seconds:.1f} s, {d.simulations} simulations)")
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _plot_errors(d, path, after_err, label):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    chans = list(d.baseline["per_channel"])
    before = [d.baseline["per_channel"][c]["error"] for c in chans]
    fig, ax = plt.subplots(figsize=(max(5.5, 1.4 * len(chans) + 3.0), 4.0))
    x = np.arange(len(chans))
    w = 0.38
    b1 = ax.bar(x - w / 2, before, w, color="0.55", label="model as given")
    bars = [b1]
    if after_err is not None:
        b2 = ax.bar(x + w / 2, [after_err[c] for c in chans], w, color="C2",
                    label=f"after ({label})")
        bars.append(b2)
    for bs in bars:
        for b in bs:
            ax.annotate(f"{b.get_height():.3g}", (b.get_x() + b.get_width() / 2,
                                                  b.get_height()),
                        ha="center", va="bottom", fontsize=8, xytext=(0, 2),
                        textcoords="offset points",
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.axhline(d.noise_level, color="C3", lw=1, ls="--",
               label=f"noise level {d.noise_level:.3g}")
    ax.set_yscale("log")
    ax.set_xticks(x, chans, fontsize=9)
    ax.set_xlim(-0.9, len(chans) - 0.1)
    ax.set_ylabel("NRMSE  rms(model - data) / rms(data)", fontsize=9)
    ax.set_title("error per channel, before and after", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(axis="y", alpha=0.3, which="both")
    lo = min([v for v in before + (list(after_err.values()) if after_err else []) if v > 0] +
             [d.noise_level or 1e-3])
    ax.set_ylim(lo / 3, max(before) * 30)   # room for the legend above the bars
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
