"""The C printer and the pieces every emitter shares: the code templates (found through one
function), common-subexpression blocks, parameter locals and header lines."""
from __future__ import annotations

from pathlib import Path
from string import Template

import sympy as sp
from sympy.printing.c import C99CodePrinter

from ..derive.kane import KaneEquations
from ..model.description import ModelDescription
from ..model.expressions import c_comment, safe_file_label
from ..version import __version__


def template_dir() -> Path:
    """The templates/ folder: beside the package in a checkout, or installed with it."""
    package = Path(__file__).resolve().parents[1]       # kanegen/
    for cand in (package.parent / "templates", package / "templates"):
        if (cand / "kg_tree.h").is_file():
            return cand
    raise FileNotFoundError("kanegen templates not found (expected templates/kg_tree.h)")


def load_template(name: str) -> str:
    """The text of a file in templates/."""
    return (template_dir() / name).read_text()


def template_snippets() -> dict:
    text = load_template("snippets.c.tmpl")
    out, current = {}, None
    for line in text.splitlines(keepends=True):
        if line.startswith("@@ "):
            current = line[3:].strip()
            out[current] = ""
        elif current:
            out[current] += line
    return {k: Template(v) for k, v in out.items()}


class KanegenCPrinter(C99CodePrinter):
    """C printer: parameters as p_<name>, math through KG_* macros (real or complex)."""

    _MACROS = {"sin": "KG_SIN", "cos": "KG_COS", "tan": "KG_TAN", "tanh": "KG_TANH",
               "exp": "KG_EXP", "log": "KG_LOG"}

    def __init__(self, parameters, real=False):
        super().__init__({"full_prec": True})
        self.parameters = set(parameters)
        self.real = real

    def _print_Symbol(self, expr):
        name = expr.name
        if name in self.parameters:
            return f"p_{name}"
        return name

    def _print_Function(self, expr):
        fname = type(expr).__name__
        if fname in self._MACROS:
            call = fname if self.real else self._MACROS[fname]
            return f"{call}({', '.join(self._print(a) for a in expr.args)})"
        return super()._print_Function(expr)

    _print_sin = _print_cos = _print_tan = _print_tanh = _print_exp = _print_log = _print_Function

    # functions with a kink or a jump: C's fabs, fmin, fmax and comparisons have no complex
    # counterpart that is analytic, so code shared by both scalar types calls the helpers of
    # templates/kg_kinks.h, which compare real parts (and pick the complex step's branch at a
    # tie); the real-only printer keeps C's own
    def _print_Abs(self, expr):
        if self.real:
            return super()._print_Abs(expr)
        return f"KG_ABS({self._print(expr.args[0])})"

    def _print_sign(self, expr):
        if self.real:
            return super()._print_sign(expr)
        return f"KG_SIGN({self._print(expr.args[0])})"

    def _nested(self, macro, args):
        first = self._print(args[0])
        if len(args) == 1:
            return first
        return f"{macro}({first}, {self._nested(macro, args[1:])})"

    def _print_Min(self, expr):
        if self.real:
            return super()._print_Min(expr)
        return self._nested("KG_MIN", expr.args)

    def _print_Max(self, expr):
        if self.real:
            return super()._print_Max(expr)
        return self._nested("KG_MAX", expr.args)

    # functions with no KG_ macro in the model's .c files: of a coordinate or a speed (a
    # generalized force's expression) they are kg_kinks.h's type-generic KG_ASIN ... KG_ATAN2,
    # which keep the complex step's derivative; of parameters only (doubles) C's own
    def _type_generic(self, expr, macro):
        if self.real or all(s.name in self.parameters for s in expr.free_symbols):
            return super()._print_Function(expr)
        return f"{macro}({', '.join(self._print(a) for a in expr.args)})"

    def _print_asin(self, expr):
        return self._type_generic(expr, "KG_ASIN")

    def _print_acos(self, expr):
        return self._type_generic(expr, "KG_ACOS")

    def _print_atan(self, expr):
        return self._type_generic(expr, "KG_ATAN")

    def _print_sinh(self, expr):
        return self._type_generic(expr, "KG_SINH")

    def _print_cosh(self, expr):
        return self._type_generic(expr, "KG_COSH")

    def _print_atan2(self, expr):
        if self.real or all(s.name in self.parameters for s in expr.free_symbols):
            return super()._print_atan2(expr)
        return f"KG_ATAN2({self._print(expr.args[0])}, {self._print(expr.args[1])})"

    def _print_Pow(self, expr):
        b, e = expr.base, expr.exp
        bs = self.parenthesize(b, 100)
        sqrt = "sqrt" if self.real else "KG_SQRT"
        if e == 2:
            return f"{bs}*{bs}"
        if e == 3:
            return f"{bs}*{bs}*{bs}"
        if e == -1:
            return f"1.0/{bs}"
        if e == -2:
            return f"1.0/({bs}*{bs})"
        if e == sp.Rational(1, 2):
            return f"{sqrt}({self._print(b)})"
        if e == -sp.Rational(1, 2):
            return f"1.0/{sqrt}({self._print(b)})"
        powf = "pow" if self.real else "KG_POW"
        return f"{powf}({self._print(b)}, {self._print(e)})"

    def _print_Float(self, expr):
        # shortest repr that round-trips: stable and readable
        return repr(float(expr))

    def _print_Rational(self, expr):
        return f"{float(expr.p)!r}/{float(expr.q)!r}"


def header_lines(model: ModelDescription, eqs: KaneEquations) -> list:
    """The comment header of every generated file: what the model is, structurally. The
    provenance (source file hash, tool versions) and the parameter defaults are in
    metadata.json only, so editing a comment or a default in the model file changes no code
    file and recompiles nothing."""
    return [f"{eqs.topology.n_bodies} bodies, {eqs.n} coordinates, effects: "
            f"{', '.join(model.effects) or 'none'}"]


def provenance(model: ModelDescription) -> dict:
    """Where a generated model came from: its file, that file's sha256, the tools' versions."""
    return {"source": safe_file_label(model.source), "source_sha256": model.source_hash,
            "kanegen": __version__, "sympy": sp.__version__}


def cse_block(exprs, printer, snippets, start=0):
    """CSE over a list of expressions -> (C lines, reduced expressions, next index)."""
    def names():
        k = start
        while True:
            yield sp.Symbol(f"x{k}", real=True)
            k += 1
    gen = names()
    repl, reduced = sp.cse(exprs, symbols=gen, order="canonical")
    lines = [snippets["cse_line"].substitute(symbol=str(s), expr=printer.doprint(e))
             for s, e in repl]
    return lines, reduced, start + len(repl)


def used_symbols(exprs) -> set:
    """Names of the symbols the expressions use."""
    syms = set()
    for e in exprs:
        syms |= {s.name for s in sp.sympify(e).free_symbols}
    return syms


def parameter_locals(sn, model, names) -> str:
    """C declarations of the parameters a function uses, in parameter order."""
    return "".join(sn["parameter_local"].substitute(
        name=p, index=i, unit=c_comment(model.units.get(p, "")) or "parameter")
        for i, p in enumerate(model.parameters) if p in names)


def include_lines(name: str, public: str) -> str:
    """The includes that instantiate a model's kernels for one scalar type: the generic tree
    assembly (kg_*.h, from templates/ at build time), the model's own header, the public
    equations (kg_equations.h or kg_explicit.h) and the first-order form."""
    return (f'#include "kg_tree.h"\n#include "{name}_model.h"\n#include "{public}"\n'
            '#include "kg_rhs.h"')


def template_headers() -> list:
    """The generic C headers (templates/kg_*.h) every model is compiled with, by name."""
    return sorted(template_dir().glob("kg_*.h"))
