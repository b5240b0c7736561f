"""The starter model files of ``kanegen new``: a small model of each kind, built with the Python
API (:class:`~kanegen.model.builder.Model`) and written as TOML with a comment above every key from
the schema (:data:`~kanegen.model.schema.SECTIONS`), options left at their defaults shown
commented out. The file's header is ``templates/new_model.toml.tmpl``.

Nothing here is a hand-kept copy of the reference: the keys, their order, units, defaults and
meanings come from the schema the reader checks, and the starter is read back by the reader in
the tests (``tests/test_starter.py``).
"""
from __future__ import annotations

import textwrap
from string import Template

from ..errors import KanegenError, did_you_mean
from ..model.builder import Model
from ..model.description import LAW_KINDS
from ..model.expressions import name_problem
from ..model.schema import LAW_DOC, SECTIONS, Key, section_keys
from ..model.writer import toml_value

WIDTH = 96      # comment lines wrap here (the checkout's line length is 100)


def _pendulum(name: str) -> tuple:
    """A damped pendulum pushed at its bob, on a base that can be shaken along x."""
    m = Model(name, description="A damped pendulum swinging about y, pushed at its bob",
              gravity=[0, 0, "-g"], parameters={
                  "m": {"value": 1.0, "unit": "kg", "doc": "bob mass"},
                  "l": {"value": 1.0, "unit": "m", "doc": "pivot to bob"},
                  "g": {"value": 9.81, "unit": "m/s^2", "doc": "gravity"},
                  "c": {"value": 0.05, "unit": "N m s/rad", "doc": "pivot damper"},
                  "F0": {"value": 0.5, "unit": "N", "doc": "push amplitude"},
                  "f_push": {"value": 0.5, "unit": "Hz", "doc": "push frequency"},
                  "a_base": {"value": 0.0, "unit": "m/s^2",
                             "doc": "base shaking amplitude (0: still)"}})
    m.add_body("bob", parent="ground", joint="revolute", axis="y", mass="m",
               mass_centre=[0, 0, "-l"], inertia=[1e-3, 1e-3, 1e-3],
               dof={"bob_ry": {"damping": "c"}})
    m.add_load("push", "bob", {"type": "harmonic", "amplitude": "F0", "frequency": "f_push"},
               kind="force", point=[0, 0, "-l"], direction="x", frame="ground")
    m.add_output("bob_ax", "bob", point=[0, 0, -1.0], quantity="acceleration", axis="x")
    m.set_ground_motion("x", acceleration={"type": "harmonic", "amplitude": "a_base",
                                           "frequency": "f_push"})
    return m, "push", "bob_ax", "0 5"


def _chain(name: str) -> tuple:
    """Three carts in series on springs and dampers along x, the first one on a shaker."""
    m = Model(name, description="Three carts on springs and dampers along x, on a shaker",
              parameters={
                  "m": {"value": 1.0, "unit": "kg", "doc": "cart mass"},
                  "k": {"value": 400.0, "unit": "N/m", "doc": "spring between carts"},
                  "c": {"value": 0.8, "unit": "N s/m", "doc": "damper between carts"},
                  "F0": {"value": 1.0, "unit": "N", "doc": "pulse on the last cart"},
                  "a_base": {"value": 0.0, "unit": "m/s^2",
                             "doc": "shaker amplitude (0: still)"},
                  "f_base": {"value": 2.0, "unit": "Hz", "doc": "shaker frequency"}})
    parent = "ground"
    for i in (1, 2, 3):
        m.add_body(f"cart{i}", parent=parent, joint="prismatic", axis="x", mass="m",
                   location=[0 if i == 1 else 0.3, 0, 0], inertia=[0.01, 0.01, 0.01],
                   dof={f"cart{i}_tx": {"stiffness": "k", "damping": "c"}})
        parent = f"cart{i}"
    m.add_load("kick", "cart3", {"type": "pulse", "amplitude": "F0", "start": 0.1,
                                 "duration": 0.05}, direction="x")
    m.add_output("cart3_ax", "cart3", quantity="acceleration", axis="x")
    m.set_ground_motion("x", acceleration={"type": "harmonic", "amplitude": "a_base",
                                           "frequency": "f_base"})
    return m, "ground_acceleration", "cart3_ax", "0 5"


def _rod(name: str) -> tuple:
    """A plastic blade (the rod seed's material) turning at a constant rate, pushed across at
    its tip."""
    m = Model(name, description="An elastic blade turning about z, pushed across at its tip",
              parameters={
                  "L": {"value": 1.0, "unit": "m", "doc": "blade length"},
                  "rho": {"value": 1200.0, "unit": "kg/m^3", "doc": "density"},
                  "A": {"value": 1e-4, "unit": "m^2", "doc": "cross-section area"},
                  "E_rod": {"value": 3e9, "unit": "N/m^2", "doc": "Young's modulus"},
                  "omega": {"value": 10.0, "unit": "rad/s", "doc": "turning rate"},
                  "F0": {"value": 1.0, "unit": "N", "doc": "tip push amplitude"},
                  "f_push": {"value": 5.0, "unit": "Hz", "doc": "tip push frequency"}})
    m.add_rod("blade", parent="ground", length="L", density="rho", area="A", young="E_rod",
              modes=4, fields="in_plane",
              rotation={"type": "constant_rate", "rate": "omega"})
    m.add_load("tip_push", "blade", {"type": "harmonic", "amplitude": "F0",
                                     "frequency": "f_push"},
               point=["L", 0, 0], direction="y", frame="body")
    return m, "tip_push", "blade_v1", "0 1"


KINDS = {"pendulum": _pendulum, "chain": _chain, "rod": _rod}


def starter_model(kind: str = "pendulum", name: str | None = None) -> tuple:
    """(:class:`Model`, an input, an output, a time span) of the starter ``kind`` named
    ``name`` (default ``my_<kind>``): the model, one FRF and the simulation span (s, "T0 T1")
    the header suggests."""
    if kind not in KINDS:
        raise KanegenError(f"unknown starter kind '{kind}'{did_you_mean(kind, KINDS)}; kinds: "
                           f"{', '.join(KINDS)}")
    name = name or f"my_{kind}"
    problem = name_problem(name)
    if problem:
        raise KanegenError(f"model name: {problem}")
    return KINDS[kind](name)


def starter_text(kind: str = "pendulum", name: str | None = None, file: str | None = None) -> str:
    """The commented model file of :func:`starter_model` (``file``: the name the header's
    example commands use, default ``<name>.toml``)."""
    from ..codegen.printer import load_template
    model, inp, out, span = starter_model(kind, name)
    data = model.to_dict()
    name = data["name"]
    return Template(load_template("new_model.toml.tmpl")).substitute(
        name=name, kind=kind, file=file or f"{name}.toml", input=inp, output=out, span=span,
        tables="\n".join(_model_lines(data)))


# ----------------------------------------------------------------------------------------
# the commented TOML
# ----------------------------------------------------------------------------------------
def _comment(text: str, indent: str = "") -> list:
    """``text`` as comment lines (``indent``: after the ``#``, for a list inside a comment)."""
    return textwrap.wrap(text, WIDTH, initial_indent=f"# {indent}",
                         subsequent_indent=f"#   {indent}", break_on_hyphens=False)


def _plain_default(key: Key) -> str:
    if key.required:
        return "required"
    if key.default is None:
        return "optional"
    if isinstance(key.default, tuple):
        return "default " + toml_value(list(key.default))
    return f"default {toml_value(key.default)}"


def _about(key: Key) -> str:
    """A key's comment: meaning, unit, choices and default, from the schema."""
    parts = [key.doc]
    if key.unit:
        parts.append(f"in {key.unit}")
    if key.choices and key.type == "law":
        parts.append("a law table {type = ..., ...} of type " + ", ".join(key.choices))
    elif key.choices:
        parts.append("one of " + ", ".join(key.choices))
    return "; ".join(parts) + f" ({_plain_default(key)})"


def _law_about(law: dict) -> str:
    kind = law.get("type")
    args = ", ".join(a + ("" if d is None else f" (default {d})")
                     for a, d in LAW_KINDS.get(kind, {}).items())
    return f"this law: {kind} = {LAW_DOC.get(kind, '')}; its keys: {args or 't, value'}"


def _key_lines(section: str, table: dict) -> list:
    """Each key of the schema's ``section`` in its order: set in ``table`` as ``key =
    value``, else an option commented out (``# key = default``); a comment above each."""
    lines = []
    for key in SECTIONS[section][1]:
        if key.type in ("table", "tables"):
            continue
        lines += _comment(_about(key))
        if key.name in table:
            value = table[key.name]
            if key.type == "law" and isinstance(value, dict):
                lines += _comment(_law_about(value))
            lines.append(f"{key.name} = {toml_value(value)}")
        elif key.type == "law" or (key.type == "expression" and isinstance(key.default, str)):
            lines.append(f"# {key.name} = ...")    # a law, or a default in words
        elif not key.required and key.default is not None:
            default = list(key.default) if isinstance(key.default, tuple) else key.default
            lines.append(f"# {key.name} = {toml_value(default)}")
        else:
            lines.append(f"# {key.name} = ...")
    return lines


def _model_lines(data: dict) -> list:
    top = dict(section_keys("model"))
    lines = _key_lines("model", data)
    lines += ["", "# " + "-" * (WIDTH - 2)]
    lines += _comment(top["parameters"].doc + ". " + SECTIONS["parameters"][0])
    lines.append("[parameters]")
    for pname, spec in data.get("parameters", {}).items():
        lines.append(f"{pname} = {toml_value(spec)}")
    for section in ("body", "rod", "load", "output", "generalized_force"):
        lines += ["", "# " + "-" * (WIDTH - 2)]
        lines += _comment(SECTIONS[section][0])
        items = data.get(section) or []
        if not items:
            other = {"body": "rod", "rod": "body"}.get(section)
            why = (f"a model has bodies or rods, not both: `kanegen new --kind "
                   f"{'rod' if section == 'rod' else 'pendulum'}` writes one"
                   if other else "none in this model")
            lines += _comment(f"[[{section}]]: {why}.")
            continue
        for k, item in enumerate(items):
            lines += _table_lines(section, item, explained=k == 0)
    lines += ["", "# " + "-" * (WIDTH - 2)]
    lines += _comment(SECTIONS["ground_motion"][0])
    if data.get("ground_motion"):
        lines.append("[ground_motion]")
        lines += _key_lines("ground_motion", data["ground_motion"])
    else:
        lines += _comment("[ground_motion]: none in this model.")
    return lines


def _table_lines(section: str, item: dict, explained: bool) -> list:
    """One ``[[section]]`` table; ``explained``: every key commented (the first table of its
    kind), else only the keys set."""
    lines = [f"[[{section}]]"]
    if explained:
        lines += _key_lines(section, item)
    else:
        lines += [f"{k} = {toml_value(v)}" for k, v in item.items() if k != "dof"]
    dofs = item.get("dof")
    if section == "body" and dofs:
        if explained:
            lines += _comment(section_keys("body")["dof"].doc + ". " + SECTIONS["dof"][0])
        lines.append(f"[{section}.dof]")
        if explained:
            lines.append("# the keys of a coordinate's table:")
            for key in SECTIONS["dof"][1]:
                lines += _comment(f"{key.name}: {_about(key)}", "  ")
        lines += [f"{coord} = {toml_value(law)}" for coord, law in dofs.items()]
    return lines + [""]
