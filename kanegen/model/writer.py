"""A model description written back as a model file (TOML)."""
from __future__ import annotations

import sympy as sp


def _toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif c == "\n":
            out.append("\\n")
        elif c == "\t":
            out.append("\\t")
        elif ord(c) < 32 or ord(c) == 0x7f:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def toml_value(v) -> str:
    """One TOML value: a scalar, a list, an inline table, or a SymPy expression (a number as a
    number, anything else as its text)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, sp.Basic):
        return toml_value(float(v)) if v.is_number else toml_value(str(v))
    raise TypeError(f"cannot write {v!r} to TOML")


SECTION_TABLES = ("parameters", "ground_motion")      # [name]
ARRAY_TABLES = ("body", "rod", "load", "output", "generalized_force")      # [[name]]


def to_toml(data: dict) -> str:
    """Serialise a model dictionary (as read from TOML, or :meth:`Model.to_dict`) to TOML text.

    Handles the model file's structure: scalars, lists, inline tables and [[body]]/[[load]]
    arrays of tables with their [body.dof] sub-tables. Key order is kept, so output is stable.
    """
    lines = []
    tables = {}
    for k, v in data.items():
        if (isinstance(v, dict) and k in SECTION_TABLES) or (isinstance(v, list)
                                                             and k in ARRAY_TABLES):
            tables[k] = v
        else:
            lines.append(f"{k} = {toml_value(v)}")
    for k, v in tables.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {toml_value(vv)}" for kk, vv in v.items()]
        else:
            for item in v:
                lines += _array_table(k, item)
    return "\n".join(lines) + "\n"


def _array_table(kind: str, item: dict) -> list:
    """Lines of one [[kind]] table, its [kind.dof] sub-table last."""
    lines = ["", f"[[{kind}]]"]
    sub = {}
    for kk, vv in item.items():
        if kk == "dof" and isinstance(vv, dict):
            sub[kk] = vv
        else:
            lines.append(f"{kk} = {toml_value(vv)}")
    for kk, vv in sub.items():
        if vv:     # an empty table needs no header
            lines.append(f"[{kind}.{kk}]")
            lines += [f"{c} = {toml_value(s)}" for c, s in vv.items()]
    return lines
