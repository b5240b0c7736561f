"""What ``--json`` prints: one JSON object per command, the same first keys everywhere.

Every command's result is one object ``{"schema_version": 1, "command": "frf", ...}`` on stdout
(an error with ``--json`` too: ``{"schema_version": 1, "command": ..., "error": "..."}``). The
keys of each command's object are listed once, in :data:`OUTPUTS`: ``emit`` refuses to print a
key not listed there (or to leave out one that is always there), and ``docs/cli.md``'s JSON
section is written from the same table by ``docs/make_reference.py``, so the documentation
cannot drift from what is printed. :data:`SCHEMA_VERSION` rises when a key is renamed, removed
or changes its meaning; a new key does not raise it.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Field:
    """One top-level key of a command's JSON object; ``when``: the case it appears in (empty:
    always there)."""
    name: str
    doc: str
    when: str = ""


COMMON = (
    Field("schema_version", f"the layout's version ({SCHEMA_VERSION}); it rises when a key is "
          "renamed, removed or changes meaning"),
    Field("command", "the subcommand that printed it (null for an error before one was read)"),
    Field("nulls", "where a non-finite number was printed as null: list of "
          "\"place: value (not a finite number)\"", "a result held NaN or infinity"),
)

ERROR = Field("error", "the one-line message (the exit status is non-zero)")

_RUNGS = ("list of {check, passed, value, tolerance, detail}: each rung of the ladder (value "
          "against tolerance, both in the rung's own measure)")

OUTPUTS = {
    "generate": ("derive a model and write its sources", (
        Field("model", "the model's name"),
        Field("folder", "the generated folder"),
        Field("coordinates", "number of coordinates"),
        Field("seconds", "wall time of the derivation and writing (s)"),
        Field("extensions", "the compiled files (real and complex kernels)", "--build"),
    )),
    "build": ("generate (when needed) and compile", (
        Field("folder", "the generated folder compiled"),
        Field("extensions", "the compiled files (real and complex kernels)"),
    )),
    "simulate": ("integrate a model", (
        Field("model", "the model's name"),
        Field("samples", "number of output samples"),
        Field("t_end", "the last sample's time (s)"),
        Field("method", "the --method asked for"),
        Field("linear", "whether the linearised model was integrated"),
        Field("max_abs", "coordinate -> largest |q| over the run (m or rad, as the coordinate "
              "is a translation or a rotation; `units` names which)"),
        Field("units", "coordinate -> its unit (m or rad)"),
    )),
    "modes": ("natural frequencies, damping ratios, mode shapes", (
        Field("model", "the model's name"),
        Field("proportional_damping", "true when the damping is classical (real modes)"),
        Field("summary", "the counts in words"),
        Field("counts", "class -> number of modes (oscillatory, overdamped, rigid-body, "
              "unstable)"),
        Field("modes", "list of {mode, class, description, frequency_hz, damping_ratio (null "
              "where undefined), damped_frequency_hz, growth_rate_per_s, dominant_coordinate, "
              "dominant_unit (m or rad)}"),
    )),
    "frf": ("frequency response", (
        Field("model", "the model's name"),
        Field("input", "the --input"),
        Field("input_unit", "its unit (N for a force, N m for a torque, m/s^2 for "
              "ground_acceleration)"),
        Field("responses", "one per --output: {input, output, input_unit, output_unit, "
              "frequencies_hz, magnitude (output_unit per input_unit), phase_deg, peaks: "
              "[{frequency_hz, magnitude}], warnings}"),
        Field("warnings", "what the FRF is not (an unstable equilibrium, a rigid-body mode near "
              "0 Hz): list of sentences"),
    )),
    "compare": ("model against a measurement", (
        Field("model", "the model's name"),
        Field("data", "the measurement file"),
        Field("kind", "`time` or `frequency`"),
        Field("baseline", "the model against the data: `error` (mean NRMSE over the "
              "channels) and `per_channel` (channel -> {error, rms_data, rms_residual, ...})"),
        Field("failures", "the worst windows: list of {channel, start, end (s or Hz), error}"),
        Field("bands", "the residual by frequency band, per channel"),
        Field("dependence", "channel -> how the residual depends on the state (amplitude, "
              "speed), with a one-line summary"),
        Field("warnings", "what the comparison could not do as asked: list of sentences"),
    )),
    "diagnose": ("which effect is missing", (
        Field("baseline", "the model as given against the data: {error, per_channel, ...}"),
        Field("failures", "the worst windows of the baseline"),
        Field("candidates", "ranked effects, best first: list of {effect, error, improvement, "
              "parameters, evidence, evidence_items, uncertainty, ...}; a refit verdict's "
              "first is {\"effect\": \"refit\", ...}. `uncertainty` (from the Jacobian at the "
              "optimum): `parameters` (name -> standard_error and interval_95 [lo, hi]), "
              "`correlated` (pairs of parameters with their correlation), `unidentifiable` "
              "(names), `separating` (for such pairs, the unmeasured channel that would tell "
              "them apart), `method` (`jacobian`, or `window bootstrap` when the residual is "
              "not white) and `residual_lag1`"),
        Field("adequate", "true when the model is within the noise"),
        Field("verdict_kind", "`adequate`, `refit`, `missing effect` or `unexplained`"),
        Field("unexplained", "true when no candidate or pair brings the error to the noise "
              "level with a significant gain"),
        Field("closest", "when unexplained: the fits that came closest, [{effect, error}], "
              "best first (else [])"),
        Field("not_supported", "the candidates the data do not support, each with its "
              "`reason`"),
        Field("verdict", "the verdict in one sentence"),
        Field("noise_level", "the estimated noise (NRMSE)"),
        Field("refit", "the refit of the uncertain parameters alone: {error, parameters, shift, "
              "uncertainty}"),
        Field("pairs_tried", "whether pairs of effects were tried"),
        Field("notes", "list of sentences"),
        Field("seconds", "wall time (s)"),
        Field("build_seconds", "of which builds (s)"),
        Field("simulations", "number of simulations run"),
        Field("discovery", "when no candidate explains the data: a generalized force found "
              "from a library of terms, {coordinates, terms: [{coordinate, term, expression, "
              "parameter, coefficient, unit, standard_error, interval_95, share}], error, "
              "error_before, path: [{terms, held_out_error}], expressions, refitted}; else "
              "null"),
        Field("applied", "the model file written", "--apply"),
        Field("corrected_record", "the record with a sensor fault taken out, written beside "
              "the model file (a sensor candidate)", "--apply"),
        Field("report", "the report written", "--report"),
    )),
    "add-effect": ("a model file with an effect added", (
        Field("written", "the model file written"),
        Field("new_parameters", "the parameters added"),
        Field("left_at_zero", "the new parameters not given a value (the effect does nothing "
              "until they are set)"),
        Field("built", "whether the new model was built"),
    )),
    "check": ("the verification ladder", (
        Field("model", "the model's name"),
        Field("passed", "true when every rung passed (else the exit status is 1)"),
        Field("rungs", _RUNGS),
    )),
    "reduce": ("reduced models of one channel", (
        Field("model", "the model's name"),
        Field("input", "the --input"),
        Field("output", "the --output"),
        Field("order", "the --order"),
        Field("full_states", "states of the full model"),
        Field("band_hz", "[first, last] frequency of the error band (Hz)"),
        Field("results", "one per method: {method, order, stable, error: {rel_to_peak, "
              "rel_pointwise, ...}, poles (rad/s, [re, im]), info}"),
        Field("robustness", "the study of --vary: {parameter, factors, rows, ...}", "--vary"),
    )),
    "info": ("coordinates, parameters and tree", (
        Field("model", "the model's name"),
        Field("description", "its one-line description"),
        Field("coordinates", "coordinate names, in the state's order"),
        Field("coordinate_units", "coordinate -> its unit (m or rad)"),
        Field("parameters", "name -> {default, unit}"),
        Field("inputs", "the model's input channels (loads, ground_acceleration)"),
        Field("effects", "the effects the model includes"),
        Field("bodies", "list of {name, parent, joint, coordinates}"),
        Field("lower_body_L1", "parent index of each body (0: ground), Featherstone's lambda"),
        Field("generalized_forces", "list of {name, coordinate, expression, description}: the "
              "model's [[generalized_force]] elements (expression of q and u, SymPy's "
              "spelling)", "the model has any"),
    )),
}

current_command = None      # set by kanegen.cli.main while it runs a command


class UndocumentedOutput(RuntimeError):
    """A command printed a key its entry in OUTPUTS does not list (a bug, not bad input)."""


def _checked(command: str, payload: dict):
    fields = {f.name: f for f in OUTPUTS[command][1]}
    extra = [k for k in payload if k not in fields]
    missing = [k for k, f in fields.items() if not f.when and k not in payload]
    if extra or missing:
        raise UndocumentedOutput(f"{command} --json: keys {extra} are not in "
                                 f"kanegen.cli.output.OUTPUTS, {missing} are missing")


def document(command: str, payload: dict) -> dict:
    """The object ``command --json`` prints: the common keys first, then ``payload`` (checked
    against :data:`OUTPUTS`)."""
    _checked(command, payload)
    return {"schema_version": SCHEMA_VERSION, "command": command, **payload}


def emit(command: str, payload: dict, indent=None):
    """Print ``command``'s result as its one JSON object (see :func:`document`)."""
    from .common import to_json
    print(to_json(document(command, payload), indent=indent))


def emit_error(message: str):
    """An error as the one JSON object of a ``--json`` command line."""
    print(json.dumps({"schema_version": SCHEMA_VERSION, "command": current_command,
                      "error": message}), flush=True)
    sys.stdout.flush()


def json_markdown() -> str:
    """The JSON section of docs/cli.md, from :data:`OUTPUTS`."""
    def present(f):
        if not f.when:
            return "always"
        return f"with `{f.when}`" if f.when.startswith("--") else f.when

    def rows(fields):
        return [f"| `{f.name}` | {present(f)} | {f.doc} |" for f in fields]
    out = ["## JSON output", "",
           f"With `--json` every command prints one JSON object on stdout (schema version "
           f"{SCHEMA_VERSION}). Its first keys are the same for all commands:", "",
           "| key | present | meaning |", "|---|---|---|"]
    out += rows(COMMON)
    out += ["", "An error (bad arguments, a model or file problem) is the object "
            "`{\"schema_version\": ..., \"command\": ..., \"error\": \"...\"}` and a non-zero "
            "exit status.", ""]
    for command, (what, fields) in OUTPUTS.items():
        out += [f"### kanegen {command} --json", "", f"The result ({what}):", "",
                "| key | present | meaning |", "|---|---|---|"]
        out += rows(fields)
        out.append("")
    return "\n".join(out)
