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
  coulomb_friction  Fc_<coord>  Coulomb level (N or N m), fitted >= 0, and vs_<coord>, its
                                smoothing speed (m/s or rad/s), fitted from 20 % of the
                                coordinate's rms speed in the record
  cubic_stiffness   k3_<coord>  cubic spring (N/m^3 or N m/rad^3), any sign
  quadratic_damping c2_<coord>  drag -c2 |u| u (N s^2/m^2 or N m s^2/rad^2), >= 0
  backlash          gap_<coord> the joint's spring acts only outside a gap of this width
                                centred at rest (m or rad), >= 0
  bilinear_stiffness dk_<coord> extra stiffness on the side q < rest (N/m or N m/rad), any sign
  gravity           g_fit       gravity along -z of the ground (m/s^2), >= 0; when the file
                    (or g_scale) gives a gravity vector but not the effect: that vector times
                                g_scale (dimensionless, >= 0)
  large_motion      (none)      the nonlinear terms a linearised model drops
  centrifugal       (none)      terms quadratic in the prescribed rotation rates
  coriolis          (none)      cross terms of the coordinates' rates and the prescribed rates
and the faults of the sensors, which act on the channels, not on the model (:mod:`.sensors`):
  sensor_delay      sensor.delay      every channel's delay behind the inputs (s), any sign
  sensor_gain       gain.<channel>    a channel's calibration error (1): it reads (1 + g) y
  sensor_offset     offset.<channel>  a channel's constant offset (the channel's unit)
Unless named in ``candidates``, the rarer joint laws (EXTENDED: quadratic_damping, backlash,
bilinear_stiffness) and the sensor candidates are fitted only when no single of the others
closes the gap (the common omissions are suspected first).
centrifugal and coriolis apply to models with a prescribed rotation (a turntable, a rotating
rod); they are switched at code generation, so each combination is its own build of the
superset model (built in parallel, cached by the generated code's hash). coulomb_friction and
cubic_stiffness have no linear part: a small-motion model (no large_motion) keeps its
linearised kinematics and gets the joint laws in full (CompiledModel.joint_law_remainder).
Per-coordinate effects are located first (a score test at the refit, see
:func:`~.locate.screen_coordinates`) and fitted at the coordinates that tell.

Parsimony: when a single candidate reaches the noise level only by moving an uncertain
parameter by more than REFIT_SHIFT (relative), pairs are tried as well, and a candidate or pair
that reaches the noise level with the model's own values ranks first (at a single spin rate a
centrifugal term and a softer spring are indistinguishable; the sentence says so).

The modules, in the order a diagnosis uses them: :mod:`.candidates` (the catalogue, adding an
effect to a model dictionary, the superset model's builds), :mod:`.fit` (the least-squares
fitter, time- or frequency-domain residual), :mod:`.locate` (noise level, probe scales, where a
per-coordinate effect acts), :mod:`.search` (the refit, singles and pairs), :mod:`.features` and
:mod:`.evidence` (what in the data points to an effect), :mod:`.verdict` (ranking, verdict),
:mod:`.report` (:class:`Diagnosis`, the report) and :mod:`.apply` (new model files).
"""
from __future__ import annotations

import time
from contextlib import ExitStack
from pathlib import Path

from ...blas import single_blas_thread
from ...build import cache_root
from ...errors import InputError
from ...model.reader import read_model
from ...progress import step
from ..files import Measurement, read_measurement
from .apply import (
    add_effect_to_file,
    apply_candidate,
    apply_discovery,
    correct_record,
    with_effects,
    write_model,
)
from .candidates import (
    CANDIDATES,
    COMPILED,
    COMPLIANT,
    EXTENDED,
    NONLINEAR,
    PARAMETRIC,
    PER_DOF,
    Candidate,
    Variants,
    add_effect,
    applicable_candidates,
    check_candidate_names,
    free_coordinates,
    has_prescribed_rotation,
    read_model_data,
    superset_model,
)
from .compliant import check_releases
from .discover import Discoverer
from .features import frf_peaks, spectral_peaks, spin_rates
from .fit import Fitter
from .locate import MAX_LOCAL, frf_noise_level, noise_level
from .refit import physical_parameters, uncertain_parameters
from .report import Diagnosis, write_report
from .search import (
    MAX_SIMULATION_SECONDS,
    Search,
    first_builds,
    identifiable_candidates,
)
from .sensors import SENSOR, applicable_sensors, channel_groups
from .verdict import NEGLIGIBLE, REFIT_SHIFT, judge

__all__ = ["CANDIDATES", "COMPILED", "NONLINEAR", "PARAMETRIC", "PER_DOF", "MAX_LOCAL",
           "REFIT_SHIFT", "NEGLIGIBLE", "MAX_SIMULATION_SECONDS", "Candidate", "Diagnosis",
           "diagnose", "read_model_data", "free_coordinates", "has_prescribed_rotation",
           "add_effect", "noise_level", "frf_noise_level", "spectral_peaks", "frf_peaks",
           "spin_rates", "with_effects", "write_model", "apply_candidate", "correct_record",
           "apply_discovery",
           "add_effect_to_file", "write_report"]


def diagnose(model_file, data_file, candidates=None, uncertain=None, pairs=True,
             max_nfev=40, cache_dir=None, x0=None, fit_x0=True, compliant=None,
             discover=True) -> Diagnosis:
    """Rank the candidate effects by how much they reduce the model-vs-data error.

    model_file: a model TOML file; data_file: a measurement CSV (or a
    :class:`~kanegen.measure.Measurement`); candidates: effects to try (default: every one
    in CANDIDATES the model lacks and that applies to it); uncertain: parameters refitted with
    every candidate (default: of the physical parameters -- joint springs, dampers and laws,
    masses, inertias, geometry -- those the data identify, by sensitivity and identifiability;
    [] for none); pairs: try
    pairs when no single candidate closes the gap; max_nfev: residual evaluations a least-squares
    fit may take; cache_dir: where the candidate models are built (default: the build cache);
    x0: known initial values {coordinate: q, <coordinate>_rate: u} (m or rad, and per s), used
    as given (the other measured ones fitted); fit_x0=False: no initial value fitted;
    compliant: the degrees of freedom the model holds fixed that could be compliant,
    ["body.primitive", ...] (primitive tx ... rz): each released with a fitted spring and
    damper (the compliant_joint candidate, tried with the common ones); discover: when no
    candidate explains the data (an unexplained verdict on a time record), look for the form
    of the missing generalized force (:mod:`.discover`)."""
    with ExitStack() as opened, single_blas_thread():
        return _diagnose(model_file, data_file, candidates, uncertain, pairs, max_nfev,
                         cache_dir, opened, x0, fit_x0, compliant, discover)


def _diagnose(model_file, data_file, candidates, uncertain, pairs, max_nfev, cache_dir,
              opened, x0=None, fit_x0=True, compliant=None, discover=True):
    t0 = time.perf_counter()
    model_file, notes = Path(model_file), []
    original = read_model_data(model_file)
    desc = read_model(model_file)   # full validation with file-named errors
    if isinstance(data_file, Measurement) and data_file.kind != "time":
        raise InputError(f"{data_file.source}: diagnose works on time-domain data "
                         "(t,<channel>,...)")
    check_candidate_names(candidates)
    releases = check_releases(compliant, original, model_file)
    cands = applicable_candidates(candidates, original, set(desc.effects), notes)
    if COMPLIANT in cands and not releases:
        if candidates:
            notes.append("compliant_joint: not tried -- name what could be compliant with "
                         "--compliant body.primitive (e.g. mount.tx)")
        cands = [c for c in cands if c != COMPLIANT]
    # the user's own model is never compiled here: the superset with its new parameters at
    # zero is the same model; the compile-time effects are variants of it, built in the
    # background (the base first) while the fits go on
    superset, new_params = superset_model(original, desc.effects, cands)
    variants = Variants(superset, Path(cache_dir) if cache_dir else cache_root() / "diagnose",
                        f"{original['name']}_diagnose")
    opened.callback(variants.close)
    variants.prepare(first_builds(cands, pairs))
    model = variants.get()
    data = data_file if isinstance(data_file, Measurement) else read_measurement(data_file,
                                                                                 model)
    cands = identifiable_candidates(cands, data, notes)
    cands, sensor_params = applicable_sensors(cands, data, desc, candidates, notes,
                                              model.outputs)
    new_params.update(sensor_params)
    uncertain = uncertain_parameters(model, original, uncertain, model_file)
    # a free response (no measured input, no load or base motion of the model's own) is
    # scanned on its first part, where its energy is
    fitter = Fitter(data, max_nfev, x0, fit_x0, free=not data.inputs and not model.inputs)
    for kind in {fitter.kind, fitter.full}:   # the channels' groups, for delays by group
        kind.groups = channel_groups(data.channels, model.outputs)
    opened.callback(fitter.close)
    noise = frf_noise_level(data) if data.kind == "frequency" else noise_level(data)
    search = Search(model, data, fitter, variants, new_params, uncertain,
                    linear_base="large_motion" not in desc.effects,
                    physical=physical_parameters(model, original), noise=noise)
    search.releases = releases
    if uncertain is None:
        notes.append("refitted with every candidate (chosen by sensitivity and "
                     "identifiability): " + (", ".join(search.uncertain) or "none") +
                     "".join(f"; {k} left out: {v}" for k, v in search.left_out.items()))
    baseline, e0 = search.baseline, search.e0
    notes += baseline.warnings    # a unit mistake explains more than any missing effect
    floor = 1.5 * noise + 1e-3
    cands = search.affordable(cands, candidates, notes)
    if e0 <= floor:
        notes.append("the baseline error is already at the noise level: no candidate can "
                     "improve it beyond what the noise allows, so none was fitted")
        results, rejected, tried_pairs = [], [], False
    else:
        # unless named, the rarer joint laws and the sensor faults are suspected only when
        # the common effects cannot explain
        reserve = [c for c in cands if c in SENSOR or c in EXTENDED] if candidates is None \
            else []
        results, rejected, tried_pairs = search.run(
            [c for c in cands if c not in reserve], floor, pairs, notes, noise, reserve)
    how = fitter.describe()
    if how:
        notes.append(how)
    search.describe(results + rejected)
    search.suggest_channels(results)
    text, adequate = judge(e0, floor, search.refit, results, search.base_p, tried_pairs)
    found = None
    if discover and text.startswith("unexplained") and data.kind == "time":
        closest = min([c.error for c in results + rejected if not c.no_effect] +
                      ([search.refit["error"]] if search.refit else [e0]))
        step(1, 1, "discovering the form of the missing force")
        found = Discoverer(search, original, variants.folder,
                           f"{original['name']}_diagnose").run(closest, notes)
        if found is not None:
            text += (f"; discovered: a generalized force at {', '.join(found.coordinates)} "
                     f"takes the error to {found.error:.4g} (see discovery)")
    return Diagnosis({"error": e0, "per_channel": baseline.per_channel}, baseline.failures,
                     results, adequate, text, noise, search.refit, time.perf_counter() - t0,
                     str(model_file), original, notes=notes, tried_pairs=tried_pairs,
                     floor=floor, build_seconds=variants.build_seconds,
                     simulations=fitter.simulations, comparison=baseline, measurement=data,
                     not_supported=rejected, discovery=found)
