"""Writing what a diagnosis found into model files: a model dictionary with effects added and
values set (:func:`with_effects`), written and checked (:func:`write_model`), the best candidate
applied (:func:`apply_candidate`) and ``kanegen add-effect`` (:func:`add_effect_to_file`).
Never overwrites the user's model file."""
from __future__ import annotations

import copy
from pathlib import Path

from ...atomic import write_atomic
from ...errors import InputError, ModelError, did_you_mean
from ...loader import load
from ...model import Model
from ...model.edits import set_parameter
from ...model.reader import read_model
from ...model.writer import to_toml
from ..files import write_measurement
from .candidates import (
    COMPLIANT,
    PER_DOF,
    PHYSICAL,
    SMOOTHING_PREFIX,
    add_effect,
    free_dofs,
    read_model_data,
)
from .compliant import released_model_data
from .discover import with_discovery
from .report import Diagnosis
from .sensors import SENSOR, channel_groups, corrected, split


def with_effects(data: dict, effects, values=None, coordinates=None,
                 friction_velocity=0.05) -> tuple:
    """A model dictionary with ``effects`` added and parameter ``values`` set; returns
    (data, names of the new parameters). ``coordinates``: effect -> coordinates it is limited
    to (per-coordinate effects; default all); ``friction_velocity``: an added friction's
    smoothing speed, one or {coordinate: speed}. Friction and cubic springs added to a
    small-motion model (no large_motion) keep it one: it is simulated with its joint laws in
    full, as diagnose simulated it."""
    data = copy.deepcopy(data)
    new = []
    for eff in effects:
        data, added = add_effect(data, eff, coordinates=(coordinates or {}).get(eff),
                                 friction_velocity=friction_velocity)
        new += list(added)
    params = data.setdefault("parameters", {})
    for k, v in (values or {}).items():
        if k not in params:
            known = list(new) + [n for n in params if n not in new]
            raise InputError(f"--param {k}: not a parameter of the model with "
                             f"{'+'.join(effects)}{did_you_mean(k, known)}; new parameters: "
                             f"{', '.join(new) or 'none'}")
        data = set_parameter(Model.from_dict(data), k, float(v)).data
    return data, new


def write_model(data: dict, out_path, header="", overwrite=False, protect=()) -> Path:
    """Write a model dictionary as a new TOML file and check it reads back as a valid model.
    Refuses to overwrite an existing file (and always the files in ``protect``, the user's
    own model, unless ``overwrite``)."""
    out_path = Path(out_path)
    for pth in protect:
        if out_path.resolve() == Path(pth).resolve() and not overwrite:
            raise InputError(f"{out_path}: refusing to overwrite the model file itself "
                             "(choose another output, or pass --force)")
    if out_path.exists() and not overwrite:
        raise InputError(f"{out_path} exists; choose another name (-o/--out) or pass --force")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    text = "".join(f"# {line}\n" for line in header.splitlines()) + to_toml(data)

    def valid(tmp):   # it must be a valid model, its errors named as the file asked for
        try:
            read_model(tmp)
        except ModelError as exc:
            raise ModelError(f"{exc.reason} (so {out_path.name} was not written)",
                             str(out_path), exc.body, exc.key) from None
    return write_atomic(out_path, text, check=valid)


def apply_candidate(diagnosis: Diagnosis, out_path, index=0, overwrite=False) -> Path:
    """Write a new model file with candidate ``index`` (default: the best) added and its fitted
    values (and the refitted uncertain parameters) as defaults. Never overwrites a file unless
    ``overwrite``; the user's model file is only read. A sensor fault is not the model's: it
    leaves the model as it is (with the values refitted beside it) and goes into the record
    instead (:func:`correct_record`)."""
    if not diagnosis.candidates:
        raise InputError("no candidate to apply (" + ("the model is adequate: nothing was "
                                                      "fitted" if diagnosis.adequate else
                                                      "the model already has every candidate "
                                                      "effect") + ")")
    cand = diagnosis.candidates[index]
    effects = [e for e in cand.effect.split("+") if e not in SENSOR and e != COMPLIANT]
    # a per-coordinate effect goes where it was fitted (screened to its telling coordinates)
    where = {e: [n[len(PER_DOF[e]):] for n in cand.parameters if n.startswith(PER_DOF[e])]
             for e in effects if e in PER_DOF}
    # a fitted friction's smoothing speed (vs_<coordinate>) is written as its law's number
    values = {k: v for k, v in split({**cand.refitted, **cand.parameters})[0].items()
              if not k.startswith(SMOOTHING_PREFIX)}
    speeds = {k[len(SMOOTHING_PREFIX):]: v for k, v in cand.parameters.items()
              if k.startswith(SMOOTHING_PREFIX)}
    released = cand.released if COMPLIANT in cand.effect else None
    own = {k: v for k, v in values.items() if not (released and k.startswith(("kc_", "cc_")))}
    data, _ = with_effects(diagnosis.model_data, effects, own, coordinates=where,
                           friction_velocity=speeds or 0.05)
    if released:   # the degree of freedom released, its fitted spring and damper as defaults
        body, prim = released.rsplit(".", 1)
        data = released_model_data(data, body, prim, values)
    header = (f"{Path(diagnosis.model_file).name} + {cand.effect}, fitted by kanegen diagnose "
              f"(error {diagnosis.baseline['error']:.4g} -> {cand.error:.4g})")
    if len(effects) < len(cand.effect.split("+")):
        header += ("\nthe sensor fault is not in this model: compare it with the corrected "
                   "record diagnose wrote")
    return write_model(data, out_path, header, overwrite, protect=[diagnosis.model_file])


def apply_discovery(diagnosis: Diagnosis, out_path, overwrite=False) -> Path:
    """Write a new model file with the discovered generalized force (see
    :mod:`.discover`): the user's model plus a ``[[generalized_force]]`` at each coordinate it
    acts on, its coefficients as parameters (fitted values, units) and the uncertain
    parameters refitted with it. Never overwrites a file unless ``overwrite``."""
    found = diagnosis.discovery
    if found is None:
        raise InputError("no discovered force to apply (discovery runs when no candidate "
                         "explains the data)")
    kinds = {c: k for _, c, k in free_dofs(diagnosis.model_data)}
    data = with_discovery(diagnosis.model_data, found, kinds)
    header = (f"{Path(diagnosis.model_file).name} + a discovered generalized force at "
              f"{', '.join(found.coordinates)}, fitted by kanegen diagnose (error "
              f"{diagnosis.baseline['error']:.4g} -> {found.error:.4g})")
    return write_model(data, out_path, header, overwrite, protect=[diagnosis.model_file])


def correct_record(diagnosis: Diagnosis, out_path, index=0, overwrite=False):
    """The measurement with candidate ``index``'s sensor faults taken out (each channel (y -
    offset) / (1 + gain), read ``delay`` later: :func:`.sensors.corrected`), written as a new
    CSV; None when the candidate has no sensor fault. Never overwrites a file unless
    ``overwrite`` (and never the measurement itself). Returns (path, corrected record)."""
    cand = diagnosis.candidates[index]
    sensor = split(cand.parameters)[1]
    if not sensor:
        return None
    out_path = Path(out_path)
    source = Path(diagnosis.measurement.source)
    if source.is_file() and out_path.resolve() == source.resolve():
        raise InputError(f"{out_path}: refusing to overwrite the measurement itself (choose "
                         "another output)")
    if out_path.exists() and not overwrite:
        raise InputError(f"{out_path} exists; choose another name or pass --force")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    outputs = {o.get("name"): o for o in diagnosis.model_data.get("output", [])}
    record = corrected(diagnosis.measurement, sensor,
                       channel_groups(diagnosis.measurement.channels, outputs))
    write_measurement(record, out_path)
    return out_path, record


def add_effect_to_file(model_file, effects, values=None, out_path=None, overwrite=False,
                       build=True):
    """``kanegen add-effect``: a new model file with ``effects`` (names, or one 'a+b') added and
    parameter ``values`` set; built through the ordinary path when ``build``. Returns
    (path, new parameter names, compiled model or None)."""
    model_file = Path(model_file)
    desc = read_model(model_file)
    if isinstance(effects, str):
        effects = effects.split("+")
    for e in effects:
        if e in SENSOR:
            raise InputError(f"'{e}' is a fault of the sensors, not an effect of the model: "
                             "it cannot be added to a model file (kanegen diagnose --apply "
                             "writes the record with the fault taken out)")
        if e not in PHYSICAL:
            raise InputError(f"unknown effect '{e}'{did_you_mean(e, PHYSICAL)}; effects: "
                             f"{', '.join(PHYSICAL)}")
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
        model = load(out)
    return out, new, model
