"""The model file's schema: every table and key with its type, shape, unit, default and meaning.

One table serves two readers. :mod:`kanegen.model.reader` takes from it the keys each table
allows (an unknown key is an error with a "did you mean"), which keys are required and the
defaults and units it reads and reports; :func:`reference_markdown` writes the model-file
reference ``docs/model-file.md`` from it (``python3 docs/make_reference.py``; a test checks the
committed file is current). A key added here and not handled by the reader, or read and not
listed here, fails ``tests/test_docs.py``.
"""
from __future__ import annotations

from dataclasses import dataclass

from .description import (
    EFFECTS,
    JOINT_TYPES,
    LAW_KINDS,
    POSITION_LAWS,
    ROD_FIELDS,
    ROD_SHAPES,
    SIGNAL_LAWS,
)

REQUIRED = object()   # marks a key without a default


@dataclass(frozen=True)
class Key:
    """One key of a model-file table.

    type: what the value is -- ``expression`` (a number or a parameter expression such as
    ``"-l1/2"``), ``vector`` (3 expressions), ``axis`` ('x', '-y', ... or 3 numbers), ``law``
    (a time-law table), ``name`` (an identifier), ``text``, ``choice`` (one of ``choices``),
    ``integer``, ``numbers`` (a list of plain numbers), ``names`` (a list of identifiers),
    ``table`` or ``tables`` (``[[...]]`` sections, described by the section named ``section``).
    ``choices``: the values a ``choice`` may take, or the law types a ``law`` may have there.
    """
    name: str
    type: str
    doc: str
    default: object = None          # None: optional without a value; REQUIRED: must be given
    unit: str = ""
    choices: tuple = ()
    section: str = ""               # for table/tables keys: the section describing them

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


def _dof_unit(linear: str, angular: str) -> str:
    return f"{linear} or {angular}"


SECTIONS = {
    "model": ("The top level of a model file.", (
        Key("name", "name", "the model's name (also the generated module's)", REQUIRED),
        Key("description", "text", "one line shown by `kanegen info` and in the generated "
            "package's docstring", ""),
        Key("parameters", "table", "named parameters with defaults; every number below may be "
            "an expression of them", section="parameters"),
        Key("gravity", "vector", "gravity in ground axes", (0, 0, 0), "m/s^2"),
        Key("body", "tables", "rigid bodies, each on a joint to its parent", section="body"),
        Key("rod", "tables", "elastic rods (a model has bodies or rods, not both)",
            section="rod"),
        Key("load", "tables", "forces and torques on body points", section="load"),
        Key("output", "tables", "named body-point channels (for FRFs and measurements)",
            section="output"),
        Key("ground_motion", "table", "prescribed base motion", section="ground_motion"),
        Key("generalized_force", "tables", "forces acting directly on one coordinate, given "
            "as an expression of its position and rate", section="generalized_force"),
        Key("effects", "names", "the physics the model includes; default: what its data imply "
            "(large_motion always, gravity when `gravity` is not zero, viscous_damping when a "
            "damper is set, ...)", choices=EFFECTS),
    )),
    "parameters": ("`[parameters]`: `NAME = number` or `NAME = {value = ..., unit = ..., doc = "
                   "...}`. Names are identifiers not starting with `_`, `kg_`, `p_`, `q_`, "
                   "`u_`, `ud_`, `tip_`, `W_`, `Wd_`, not `x<digits>`, `t`, `pi`, `E` or a "
                   "function name.", (
        Key("value", "number", "the default value (a plain finite number)", REQUIRED),
        Key("unit", "text", "unit text (letters, digits, `^ * / . ( ) % + -`)", ""),
        Key("doc", "text", "what the parameter is", ""),
    )),
    "body": ("`[[body]]`: a rigid body and the joint to its parent.", (
        Key("name", "name", "the body's name", REQUIRED),
        Key("parent", "name", "the parent body's name, or `ground`", REQUIRED),
        Key("joint", "choice", "joint type: an ordered list of translations and rotations",
            "fixed", choices=JOINT_TYPES),
        Key("axis", "axis", "axis of a revolute (default z) or prismatic (default x) joint, "
            "in the joint frame"),
        Key("sequence", "text", "rotation order of `rotations`/`free` joints ('xyz', '123', "
            "'zxz', ...)", "xyz"),
        Key("normal", "choice", "normal of a `planar` joint", "z", choices=("x", "y", "z")),
        Key("dofs", "names", "the primitives of a `dofs` joint: 't' or 'r' and an axis, e.g. "
            "[\"tz\", \"ry\"]"),
        Key("coordinates", "names", "names of the joint's coordinates (default "
            "`<body>_<primitive>`, e.g. `upper_ry`)"),
        Key("location", "vector", "joint origin in the parent's frame", (0, 0, 0), "m"),
        Key("orientation", "vector", "fixed x-y-z rotation of the joint frame in the parent, "
            "before the joint's motion", (0, 0, 0), "rad"),
        Key("mass", "expression", "mass (0 for a massless body)", REQUIRED, "kg"),
        Key("mass_centre", "vector", "mass centre in the body frame", (0, 0, 0), "m"),
        Key("inertia", "inertia", "principal moments [Ixx, Iyy, Izz] or a symmetric 3x3, about "
            "the mass centre in body axes", (0, 0, 0), "kg m^2"),
        Key("dof", "table", "joint laws per coordinate: `[body.dof] NAME = {...}`",
            section="dof"),
        Key("description", "text", "what the body is", ""),
    )),
    "dof": ("`[body.dof]`: the joint law of one coordinate (a spring, damper, friction at "
            "the joint, or a prescribed motion). Units: linear for translations, angular for "
            "rotations.", (
        Key("stiffness", "expression", "linear spring", 0, _dof_unit("N/m", "N m/rad")),
        Key("damping", "expression", "viscous damper", 0, _dof_unit("N s/m", "N m s/rad")),
        Key("rest", "expression", "spring rest position", 0, _dof_unit("m", "rad")),
        Key("cubic_stiffness", "expression", "cubic spring k3 (force k3 (q - rest)^3)", 0,
            _dof_unit("N/m^3", "N m/rad^3")),
        Key("quadratic_damping", "expression", "quadratic damper c2: force -c2 abs(u) u "
            "(effect `quadratic_damping`)", 0, _dof_unit("N s^2/m^2", "N m s^2/rad^2")),
        Key("gap", "expression", "backlash: total width (>= 0) of a gap centred at `rest` in "
            "which the linear spring does not act -- force 0 for abs(q - rest) <= gap/2, else "
            "-stiffness (q - rest -+ gap/2) (effect `backlash`)", 0, _dof_unit("m", "rad")),
        Key("bilinear_stiffness", "expression", "extra stiffness dk (any sign) on the side q < "
            "rest only: force -dk min(q - rest, 0) (effect `bilinear_stiffness`)", 0,
            _dof_unit("N/m", "N m/rad")),
        Key("friction", "expression", "Coulomb friction level (smoothed by tanh)", 0,
            _dof_unit("N", "N m")),
        Key("friction_velocity", "expression", "smoothing speed: the friction force is "
            "-friction tanh(u / friction_velocity)", 1e-3, _dof_unit("m/s", "rad/s")),
        Key("prescribed", "law", "a position law: the coordinate is driven, not free",
            unit=_dof_unit("m", "rad"), choices=POSITION_LAWS),
    )),
    "rod": ("`[[rod]]`: a uniform elastic rod in the x-y plane, turning about z relative to "
            "its parent (about a ground point, or about the parent rod's deformed tip).", (
        Key("name", "name", "the rod's name", REQUIRED),
        Key("parent", "name", "the parent rod, or `ground`", "ground"),
        Key("length", "expression", "length", REQUIRED, "m"),
        Key("density", "expression", "density rho", REQUIRED, "kg/m^3"),
        Key("area", "expression", "cross-section area A", REQUIRED, "m^2"),
        Key("young", "expression", "Young's modulus E", REQUIRED, "N/m^2"),
        Key("damping", "expression", "external viscous damping beta (force -rho A beta v per "
            "length, v absolute)", 0, "1/s"),
        Key("modes", "integer", "assumed modes per field (1..60; polynomial at most 10)", 4),
        Key("fields", "choice", "`axial`: a longitudinal rod; `in_plane`: the seed's model "
            "(axial and transverse components)", "axial", choices=ROD_FIELDS),
        Key("shape", "choice", "mode family", "seed", choices=ROD_SHAPES),
        Key("base", "choice", "`attached` (u(0) = 0) or `free` (a free end; ground only)",
            "attached", choices=("attached", "free")),
        Key("rotation", "law", "prescribed rotation about z (a position law)",
            "constant 0", "rad", choices=POSITION_LAWS),
        Key("location", "vector", "pivot on the ground (first rod only)", (0, 0, 0), "m"),
        Key("offset", "expression", "distance from the pivot to the rod's first section", 0,
            "m"),
        Key("transverse_stiffness", "expression", "coefficient of v'' in the in-plane model",
            "young * area", "N"),
        Key("description", "text", "what the rod is", ""),
    )),
    "load": ("`[[load]]`: a force or torque on a body point. `body`, `kind`, `point`, "
             "`direction` and `frame` say where and which way; the `law` table (its `type` "
             "and that type's keys, see laws) says how large over time, e.g. `law = {type = "
             "\"harmonic\", amplitude = 2.0, frequency = 1.5}`. Each load is a model input "
             "under its name (`kanegen frf --input NAME`).", (
        Key("name", "name", "the load's name; it is also a model input (a measured column "
            "of that name drives it)", "load<k>"),
        Key("body", "name", "the body it acts on", REQUIRED),
        Key("kind", "choice", "force or torque", "force", choices=("force", "torque")),
        Key("point", "vector", "point of application in the body frame", (0, 0, 0), "m"),
        Key("direction", "axis", "direction of the force or torque: 'x', '-y', ... or 3 "
            "numbers (made unit length)", "z"),
        Key("frame", "choice", "axes the direction is fixed in: the ground's, or the body's "
            "(turning with it)", "ground", choices=("ground", "body")),
        Key("law", "law", "magnitude over time (the time law's value times the direction)",
            REQUIRED, "N for a force, N m for a torque", choices=SIGNAL_LAWS),
    )),
    "output": ("`[[output]]`: a named channel, a body point's motion along a ground axis "
               "(displacement and velocity relative to the base, acceleration absolute).", (
        Key("name", "name", "the channel's name", REQUIRED),
        Key("body", "name", "the body", REQUIRED),
        Key("point", "numbers", "the point in the body frame (3 plain numbers)", (0, 0, 0),
            "m"),
        Key("quantity", "choice", "what is measured", "acceleration",
            choices=("displacement", "velocity", "acceleration")),
        Key("axis", "choice", "ground axis", "z", choices=("x", "y", "z")),
    )),
    "ground_motion": ("`[ground_motion]`: prescribed motion of the ground (a shaker table, a "
                      "seat); the input `ground_acceleration`.", (
        Key("direction", "axis", "direction of the motion: 'x', '-y', ... or 3 numbers", "z"),
        Key("acceleration", "law", "acceleration law (exactly one of acceleration, "
            "displacement)", unit="m/s^2", choices=SIGNAL_LAWS),
        Key("displacement", "law", "displacement law (differentiated twice: harmonic only; "
            "other motions as `acceleration`)", unit="m", choices=("harmonic",)),
    )),
    "generalized_force": ("`[[generalized_force]]`: a generalized force acting directly on one "
                          "free coordinate of a rigid-body model, an expression of numbers, "
                          "parameters and the two symbols `q` and `u`, that coordinate's "
                          "position and rate (no other coordinate), e.g. `expression = "
                          "\"-cd2*abs(u)*u - k3x*(q - 0.01)**3\"`. Always active (no effect "
                          "switches it); several on one coordinate add. A model without "
                          "`large_motion` keeps it in full, as its nonlinear joint laws. It is "
                          "non-conservative in general: `kanegen check` counts its work, and "
                          "the spring energy leaves it out.", (
        Key("name", "name", "the force's name (unique among the model's names)", REQUIRED),
        Key("coordinate", "name", "the free (not prescribed) coordinate it acts on", REQUIRED),
        Key("expression", "expression", "the force, of numbers, parameters, `q` (m or rad) and "
            "`u` (m/s or rad/s)", REQUIRED, _dof_unit("N", "N m")),
        Key("description", "text", "what the force is", ""),
    )),
}

LAW_DOC = {
    "constant": "value",
    "harmonic": "offset + amplitude sin(2 pi frequency t + phase); frequency in Hz, phase in "
                "rad",
    "pulse": "amplitude for start <= t < start + duration (s), else 0",
    "sweep": "amplitude sin(phase): a linear sine sweep from f_start to f_end (Hz) over "
             "duration (s) from start, zero outside",
    "table": "linear between samples `t` (s, strictly increasing) and `value`, held outside; "
             "at most 100,000 samples",
    "constant_rate": "position initial + rate t (a turntable)",
    "spin_up": "smooth spin-up from rest to `rate` over `duration` (s, zero jerk at both "
               "ends), then constant rate",
}


def section_keys(section: str) -> dict:
    """The keys a table allows: name -> :class:`Key`."""
    return {k.name: k for k in SECTIONS[section][1]}


def allowed(section: str) -> set:
    return set(section_keys(section))


def unit(section: str, key: str) -> str:
    return section_keys(section)[key].unit


def _default_text(key: Key) -> str:
    if key.required:
        return "required"
    if key.default is None:
        return ""
    if isinstance(key.default, tuple):
        return "[" + ", ".join(str(v) for v in key.default) + "]"
    if isinstance(key.default, str):
        return f"`{key.default}`" if key.type in ("choice", "text", "name") and key.default \
            else key.default or '""'
    return f"{key.default:g}" if isinstance(key.default, float) else str(key.default)


def reference_markdown() -> str:
    """The model-file reference (Markdown) from :data:`SECTIONS` and the law kinds."""
    out = ["# Model file reference", "",
           "Generated from `kanegen/model/schema.py` by `python3 docs/make_reference.py`; do "
           "not edit by hand. Units are SI. Every `expression` is a number or a text "
           "expression of declared parameters with `+ - * / **`, parentheses, `pi`, `E` and "
           "`sin cos tan asin acos atan atan2 sinh cosh tanh exp log sqrt abs sign min max` "
           "(read without executing anything).", ""]
    for name, (doc, keys) in SECTIONS.items():
        out += [f"## {name}", "", doc, "", "| key | type | unit | default | meaning |",
                "|---|---|---|---|---|"]
        for k in keys:
            typ = k.type
            if k.choices:
                typ += ": " + ", ".join(f"`{c}`" for c in k.choices)
            if k.section:
                typ += f" (see {k.section})"
            out.append(f"| `{k.name}` | {typ} | {k.unit} | {_default_text(k)} | {k.doc} |")
        out.append("")
    out += ["## laws", "", "A time law is a table `{type = \"...\", ...}`; its arguments are "
            "expressions.", "", "| type | arguments (default) | meaning |", "|---|---|---|"]
    for kind, args in LAW_KINDS.items():
        if kind == "table":
            text = "`t`, `value` (lists)"
        else:
            text = ", ".join(f"`{a}`" + ("" if d is None else f" ({d})") for a, d in args.items())
        out.append(f"| `{kind}` | {text} | {LAW_DOC[kind]} |")
    out += ["", "Which types a law may have depends on where it stands (the `law` rows above "
            "list them): a load's magnitude and a ground acceleration are signals ("
            + ", ".join(f"`{k}`" for k in section_keys("load")["law"].choices) + "); a "
            "prescribed coordinate and a rod's rotation follow position laws ("
            + ", ".join(f"`{k}`" for k in section_keys("dof")["prescribed"].choices) + ").",
            ""]
    return "\n".join(out)
