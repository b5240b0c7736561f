"""The candidate effects: their catalogue, adding one to a model dictionary, which apply to a
model, and the builds of the superset model (one per combination of compile-time effects)."""
from __future__ import annotations

import copy
import hashlib
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...atomic import write_atomic
from ...errors import InputError, ModelError, did_you_mean
from ...loader import load
from ...model import Model
from ...model.description import EFFECTS, default_effects
from ...model.edits import renamed, set_dofs, set_effects, set_parameters
from ...model.reader import model_from_dict
from ...model.writer import to_toml
from .sensors import PER_CHANNEL, SENSOR, is_sensor_parameter

# the joint laws a model most often lacks; EXTENDED: rarer ones, tried (with the sensor
# faults) when none of the first closes the gap, or when named
EXTENDED = ("quadratic_damping", "backlash", "bilinear_stiffness")
PARAMETRIC = ("viscous_damping", "coulomb_friction", "cubic_stiffness", "gravity") + EXTENDED
COMPILED = ("centrifugal", "coriolis")          # one build per combination
# no linear part: invisible in a transfer function
NONLINEAR = ("large_motion", "coulomb_friction", "cubic_stiffness") + EXTENDED
PHYSICAL = ("large_motion", "centrifugal", "coriolis") + PARAMETRIC
COMPLIANT = "compliant_joint"   # a released DOF: a change of structure (see .compliant)
# a sensor candidate acts on the channels (see .sensors)
CANDIDATES = PHYSICAL + (COMPLIANT,) + SENSOR
PER_DOF = {"viscous_damping": "c_", "coulomb_friction": "Fc_", "cubic_stiffness": "k3_",
           "quadratic_damping": "c2_", "backlash": "gap_", "bilinear_stiffness": "dk_"}
# the candidates fitted where they tell first: per coordinate or per channel, by prefix
LOCATED = {**PER_DOF, **PER_CHANNEL}


def located_at(name) -> str:
    """The coordinate or channel a per-coordinate or per-channel parameter acts at."""
    for prefix in LOCATED.values():
        if name.startswith(prefix):
            return name[len(prefix):]
    return name


@dataclass
class Candidate:
    """One fitted candidate (an effect, or a pair 'a+b'): its mean NRMSE ``error``, the
    ``improvement`` factor over the baseline, its fitted ``parameters`` (SI units), the
    ``evidence`` sentence and its numbers as data, ``quantities`` (name -> value, the names
    and units of :data:`.evidence.QUANTITIES`)."""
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
    quantities: dict = field(default_factory=dict)          # the evidence's numbers by name
    no_effect: bool = False     # its parameters do not change the measured channels at all
    likelihood_ratio: float = float("nan")   # its gain over the refit in noise variances
    extra_parameters: int = 0   # parameters it adds to the refit's (a structural change: 1)
    reason: str = ""            # why it is not supported by the data ("" when it is)
    items: list = field(default_factory=list)   # the evidence as data (see .evidence)
    uncertainty: object = None  # the fit's standard errors and intervals (.fit.Uncertainty)
    released: str = ""          # a compliant joint's released DOF, "body.primitive"

    def to_dict(self):
        out = {"effect": self.effect, "error": self.error, "improvement": self.improvement,
               "parameters": self.parameters, "evidence": self.evidence,
               "evidence_items": self.items, "quantities": self.quantities,
               "per_channel": self.per_channel, "refitted": self.refitted,
               "refit_shift": self.shift, "likelihood_ratio": self.likelihood_ratio,
               "extra_parameters": self.extra_parameters}
        if self.uncertainty is not None:
            out["uncertainty"] = self.uncertainty.to_dict()
        if self.reason:
            out["reason"] = self.reason
        if self.released:
            out["released"] = self.released
        return out


# ----------------------------------------------------------------------------------------
# model dictionaries and their transformations
# ----------------------------------------------------------------------------------------
def read_model_data(path) -> dict:
    """A model file as its TOML dictionary (errors name the file)."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise ModelError(f"cannot read model file: {exc.strerror}", str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"not valid TOML: {exc}", str(path)) from None


def free_dofs(data: dict) -> list:
    """(body name, coordinate name, 't' or 'r') of every free coordinate of a ``[[body]]``
    table, as the model file names them (rod coordinates get no per-DOF candidate)."""
    desc = model_from_dict(copy.deepcopy(data))
    names = [bd.get("name") for bd in data.get("body", [])]
    return [(b.name, d.name, d.kind) for b in desc.bodies if b.name in names
            for d in b.dofs if d.prescribed is None]


def free_coordinates(data: dict) -> list:
    """(body index, coordinate name) of every free coordinate of a ``[[body]]`` table."""
    names = [bd.get("name") for bd in data.get("body", [])]
    return [(names.index(body), coord) for body, coord, _ in free_dofs(data)]


def has_prescribed_rotation(data: dict) -> bool:
    """Whether a model (dictionary) has a prescribed rotation: a moving frame for centrifugal
    and Coriolis terms."""
    desc = model_from_dict(copy.deepcopy(data))
    return any(d.prescribed is not None and d.kind == "r" for b in desc.bodies for d in b.dofs)


def _gravity_given(data: dict) -> bool:
    return any(str(g).strip() not in ("0", "0.0", "-0.0") for g in data.get("gravity", [0, 0, 0]))


def _add_gravity(data: dict) -> dict:
    """``g_fit`` (m/s^2, along -z) or, when the file gives a gravity vector, ``g_scale`` (1)."""
    params = data["parameters"]
    if "g_fit" in params or "g_scale" in params:
        return {}
    if _gravity_given(data):
        params["g_scale"] = {"value": 0.0, "unit": "1"}
        data["gravity"] = [f"({g})*g_scale" for g in data["gravity"]]
        return {"g_scale": 0.0}
    params["g_fit"] = {"value": 0.0, "unit": "m/s^2"}
    data["gravity"] = [0, 0, "-g_fit"]
    return {"g_fit": 0.0}


# per-coordinate candidates: the joint-law key, the parameter prefix and the parameter's unit
# on a translation and on a rotation
PER_DOF_LAWS = {"viscous_damping": ("damping", "c_", ("N s/m", "N m s/rad")),
                "coulomb_friction": ("friction", "Fc_", ("N", "N m")),
                "cubic_stiffness": ("cubic_stiffness", "k3_", ("N/m^3", "N m/rad^3")),
                "quadratic_damping": ("quadratic_damping", "c2_",
                                      ("N s^2/m^2", "N m s^2/rad^2")),
                "backlash": ("gap", "gap_", ("m", "rad")),
                "bilinear_stiffness": ("bilinear_stiffness", "dk_", ("N/m", "N m/rad"))}


def _add_per_dof(data: dict, effect: str, friction_velocity, coordinates) -> tuple:
    """(model dictionary, {new parameter: 0}) with one new parameter at zero per free
    coordinate (or those in ``coordinates``), added by model edits."""
    key, prefix, units = PER_DOF_LAWS[effect]
    free = free_dofs(data)
    if coordinates is not None:
        names = [c for _, c, _ in free]
        for c in coordinates:
            if c not in names:
                raise InputError(f"'{c}' is not a free coordinate of the model"
                                 f"{did_you_mean(c, names)}")
        free = [f for f in free if f[1] in coordinates]
    model = Model.from_dict(data)
    tables = {b.get("name"): b for b in model.tables("body")}
    params = model.data.get("parameters", {})
    laws, new_params, speeds = {}, {}, {}
    for body, coord, kind in free:
        name = f"{prefix}{coord}"
        if name in params:
            continue
        entry = tables[body].get("dof", {}).get(coord, {})
        old = entry.get(key)
        law = {key: name if old in (None, 0, 0.0) else f"({old}) + {name}"}
        if effect == "coulomb_friction" and "friction_velocity" not in entry:
            if friction_velocity == SMOOTHING_PARAMETER:   # a parameter, set from the data
                law["friction_velocity"] = f"{SMOOTHING_PREFIX}{coord}"
                speeds[f"{SMOOTHING_PREFIX}{coord}"] = (
                    0.05, ("m/s", "rad/s")[kind == "r"],
                    "smoothing speed of the Coulomb friction (chosen from the data)")
            else:
                law["friction_velocity"] = float(
                    friction_velocity.get(coord, 0.05) if isinstance(friction_velocity, dict)
                    else friction_velocity)
        laws[(body, coord)] = law
        new_params[name] = (0.0, units[kind == "r"], None)
    model = set_parameters(set_dofs(model, laws), {**new_params, **speeds})
    return model.data, {name: 0.0 for name in new_params}


def add_effect(data: dict, effect: str, friction_velocity=0.05, coordinates=None) -> tuple:
    """A copy of a model dictionary with ``effect`` added; returns (data, {new param: start}).

    Parametric effects get one new parameter per free coordinate (or ``g_fit`` / ``g_scale``)
    at zero, so the result equals the original until they are fitted; ``coordinates`` limits
    a per-coordinate effect to those coordinates. ``friction_velocity`` (m/s or rad/s): the
    smoothing speed of an added Coulomb friction -- a number, {coordinate: number}, or
    SMOOTHING_PARAMETER for one parameter ``vs_<coordinate>`` each (not among the returned
    new parameters: diagnose sets them from the data, it does not fit them)."""
    if effect not in PHYSICAL:
        if effect == COMPLIANT:
            raise InputError("a compliant joint is a released degree of freedom: diagnose "
                             "fits it where --compliant body.primitive says, and --apply "
                             "writes it")
        if effect in SENSOR:
            raise InputError(f"'{effect}' is a fault of the sensors, not an effect of the "
                             "model: it cannot be added to a model file (diagnose --apply "
                             "writes the record with the fault taken out)")
        raise InputError(f"unknown effect '{effect}'{did_you_mean(effect, PHYSICAL)}; "
                         f"effects: {', '.join(PHYSICAL)}")
    data = copy.deepcopy(data)
    effects = list(data["effects"] if data.get("effects") is not None else
                   default_effects(model_from_dict(copy.deepcopy(data))))
    if effect not in effects:
        effects.append(effect)
    data["effects"] = [e for e in EFFECTS if e in effects]   # canonical order: stable builds
    data.setdefault("parameters", {})
    if effect in COMPILED:
        if not has_prescribed_rotation(data):
            raise InputError(f"effect '{effect}' needs a prescribed rotation (a DOF with "
                             "'prescribed = { type = \"constant_rate\", ... }'); the model "
                             "has none")
        return data, {}
    if effect == "gravity":
        return data, _add_gravity(data)
    if effect == "large_motion":
        return data, {}
    return _add_per_dof(data, effect, friction_velocity, coordinates)


SMOOTHING_PARAMETER = "parameter"
SMOOTHING_PREFIX = "vs_"
# the Coulomb friction of a candidate starts smoothed over this fraction of its coordinate's
# rms speed in the record (tanh(u / vs): within 1 % of sign(u) beyond 2.6 vs), then fitted;
# sharper, the law is too stiff for the exponential integrator's fixed point at 1 kHz (a 3-DOF
# shaker chain at 5 % fell back to LSODA)
SMOOTHING_SHARE = 0.2


def parameter_bounds(name):
    """Bounds of a candidate parameter: a cubic spring (k3_), a bilinear spring's extra
    stiffness (dk_), a discovered force's coefficients (discovered_) and a sensor's delay,
    gain or offset take any sign, the others are >= 0."""
    return (-np.inf, np.inf) if name.startswith(("k3_", "dk_", "discovered_")) or \
        is_sensor_parameter(name) else (0.0, np.inf)


# ----------------------------------------------------------------------------------------
# which candidates a diagnosis tries, and the one model that holds them all
# ----------------------------------------------------------------------------------------
def check_candidate_names(names):
    """Refuse a requested candidate effect that is not in CANDIDATES."""
    for c in names or []:
        if c not in CANDIDATES:
            raise InputError(f"unknown candidate effect '{c}'{did_you_mean(c, CANDIDATES)}; "
                             f"candidates: {', '.join(CANDIDATES)}")


def applicable_candidates(requested, original: dict, has, notes: list) -> list:
    """The candidates to try: those ``requested`` (None: every one in CANDIDATES) that the
    model (dictionary ``original``, effects ``has``) lacks and that apply to it; a requested
    one that does not apply gets a sentence in ``notes``."""
    rotating = has_prescribed_rotation(original)
    cands = []
    for c in (CANDIDATES if requested is None else requested):   # [] tries none
        if c in has:
            continue
        if c == "gravity" and "g_fit" in original.get("parameters", {}):
            continue
        if c in COMPILED and not rotating:
            if requested:
                notes.append(f"{c}: not applicable (the model has no prescribed rotation)")
            continue
        if c in PER_DOF and not free_coordinates(original):
            continue
        cands.append(c)
    return cands


def superset_model(original: dict, has, cands) -> tuple:
    """One model dictionary with every parametric candidate of ``cands`` added at zero (where
    it equals the original); returns (dictionary, effect -> {new parameter: 0})."""
    superset, new_params = copy.deepcopy(original), {}
    superset["effects"] = [e for e in EFFECTS if e in has]
    for eff in cands:
        if eff in PARAMETRIC:
            superset, added = add_effect(superset, eff, friction_velocity=SMOOTHING_PARAMETER)
            new_params[eff] = added
    return superset, new_params


def cached_model_file(folder, name, text) -> Path:
    """A model file a diagnosis builds (a variant, a release, the discovery library) in the
    diagnose cache, in a subfolder named by its text's hash: the same model reached again is
    the same file, so its build is found in the cache; written only when it differs."""
    sub = Path(folder) / hashlib.sha256(text.encode()).hexdigest()[:16]
    sub.mkdir(parents=True, exist_ok=True)
    path = sub / f"{name}.toml"
    if not path.is_file() or path.read_text() != text:
        write_atomic(path, text)
    return path


class Variants:
    """The superset model and its builds with the compile-time effects (centrifugal, coriolis)
    switched on: one model file and one compilation each. Builds run in the background, two
    at a time (each compilation is a subprocess), while the fits that need no rotation
    variant go on; :meth:`get` waits for the one it needs."""

    def __init__(self, superset: dict, folder: Path, name: str):
        self.superset, self.folder, self.name = superset, Path(folder), name
        self.futures, self.build_seconds = {}, 0.0   # seconds spent waiting for builds
        self.pool = None

    def text(self, extra):
        """(model name, TOML text) of the superset with the compile-time effects ``extra``."""
        effects = set(self.superset["effects"]) | set(extra)
        # named after its compile-time effects, so the same model reached from two files
        # (one hiding centrifugal, one hiding both) is one build
        name = self.name + "".join(f"_{e[:4]}" for e in COMPILED if e in effects)
        model = renamed(set_effects(Model.from_dict(self.superset), effects), name)
        return name, to_toml(model.to_dict())

    def _build(self, path):
        t0 = time.perf_counter()
        model = load(path)
        return model, time.perf_counter() - t0

    def prepare(self, keys):
        """Start building the variants not yet started (in the order given)."""
        for key in keys:
            key = frozenset(key)
            if key in self.futures:
                continue
            name, text = self.text(key)
            path = cached_model_file(self.folder, name, text)
            if self.pool is None:
                self.pool = ThreadPoolExecutor(max_workers=2)
            self.futures[key] = self.pool.submit(self._build, path)

    def get(self, extra=()):
        """The compiled variant with the compile-time effects ``extra`` (waits for its build)."""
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
