"""Stage 1 support: reading expressions, names and text from a model file without executing
anything.

A model file is data. Its expressions (``"-l1/2"``, ``"m*l**2/12"``) are parsed with Python's
:mod:`ast` in ``eval`` mode and only a whitelist of node kinds is accepted; the SymPy
expression is built from the tree here, so no Python code from the file ever runs (SymPy's
``parse_expr`` evaluates Python, which is why it is not used). The same module holds the
rules for names (they become C, Cython and Python identifiers) and the escaping of free text
for each place it can reach in generated code.
"""
from __future__ import annotations

import ast
import keyword
import math
import operator
import re
import warnings

import sympy as sp

from ..errors import did_you_mean

# ---------------------------------------------------------------------------------------
# Expressions
# ---------------------------------------------------------------------------------------
#: function name -> (SymPy function, allowed argument counts)
FUNCTIONS = {
    "sin": (sp.sin, (1,)), "cos": (sp.cos, (1,)), "tan": (sp.tan, (1,)),
    "asin": (sp.asin, (1,)), "acos": (sp.acos, (1,)), "atan": (sp.atan, (1,)),
    "atan2": (sp.atan2, (2,)),
    "sinh": (sp.sinh, (1,)), "cosh": (sp.cosh, (1,)), "tanh": (sp.tanh, (1,)),
    "exp": (sp.exp, (1,)), "log": (sp.log, (1,)), "sqrt": (sp.sqrt, (1,)),
    "abs": (sp.Abs, (1,)), "sign": (sp.sign, (1,)),
    "min": (sp.Min, (2, 3, 4)), "max": (sp.Max, (2, 3, 4)),
}
#: SymPy's own spellings, as ``str()`` of an expression prints them (generated metadata)
FUNCTION_ALIASES = {"Abs": "abs", "Min": "min", "Max": "max"}
CONSTANTS = {"pi": sp.pi, "E": sp.E}

MAX_EXPRESSION_LENGTH = 1000   # characters
MAX_EXPRESSION_DEPTH = 32      # nesting of operators and calls
MAX_EXPONENT = 64              # |exponent| of a power whose exponent is a plain number
MAX_MAGNITUDE = 1e100          # a value no model quantity reaches (SI units)

# the arithmetic operators (** is checked apart: its exponent is bounded)
_ARITHMETIC = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
               ast.Div: operator.truediv}


class ExpressionError(ValueError):
    """An expression text is not allowed; ``args[0]`` says what and where."""


def parse_expression(text: str, symbols: dict) -> sp.Expr:
    """A SymPy expression from ``text``, which may use numbers, the names in ``symbols``
    (name -> SymPy symbol), ``pi``, ``E``, ``+ - * / **``, parentheses and the functions in
    :data:`FUNCTIONS`. Raises :class:`ExpressionError` naming the offending part.

    >>> l = sp.Symbol("l", real=True)
    >>> parse_expression("-l/2 + sqrt(2)", {"l": l})
    -l/2 + sqrt(2)
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected a text, got {type(text).__name__}")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise ExpressionError(f"expression is {len(text)} characters long; at most "
                              f"{MAX_EXPRESSION_LENGTH} are read")
    if not text.strip():
        raise ExpressionError("empty expression")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # "invalid decimal literal" and the like
            tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        hint = "; powers are written ** (not ^)" if "^" in text else ""
        raise ExpressionError(f"not an arithmetic expression ({exc.msg}){hint}") from None
    except (ValueError, RecursionError, MemoryError):
        raise ExpressionError("not an arithmetic expression") from None
    return _Builder(text.strip(), symbols).build(tree.body, 0)


class _Builder:
    def __init__(self, text, symbols):
        self.text, self.symbols = text, symbols

    def fail(self, node, message):
        part = ast.get_source_segment(self.text, node) or self.text
        if len(part) > 60:
            part = part[:57] + "..."
        return ExpressionError(f"{message} (at '{part}')")

    def build(self, node, depth):
        if depth > MAX_EXPRESSION_DEPTH:
            raise self.fail(node, f"expression nested deeper than {MAX_EXPRESSION_DEPTH} levels")
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            operand = self.build(node.operand, depth + 1)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.BinOp) and (type(node.op) in _ARITHMETIC
                                            or isinstance(node.op, ast.Pow)):
            left = self.build(node.left, depth + 1)
            right = self.build(node.right, depth + 1)
            if isinstance(node.op, ast.Pow):
                return self.power(node, left, right)
            if isinstance(node.op, ast.Div) and right == 0:
                raise self.fail(node, "division by zero")
            return _ARITHMETIC[type(node.op)](left, right)
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        what = {ast.Attribute: "attribute access", ast.Subscript: "subscripts",
                ast.Lambda: "lambdas", ast.ListComp: "comprehensions",
                ast.GeneratorExp: "comprehensions", ast.Compare: "comparisons",
                ast.BoolOp: "'and'/'or'", ast.IfExp: "'if' expressions",
                ast.Starred: "starred arguments", ast.JoinedStr: "strings",
                ast.NamedExpr: "assignments"}.get(type(node))
        if isinstance(node, ast.BinOp):
            what = f"the operator {type(node.op).__name__}"
        raise self.fail(node, f"{what or type(node).__name__} not allowed; an expression is "
                              "numbers, parameters, + - * / **, parentheses and "
                              f"{', '.join(FUNCTIONS)}")

    def power(self, node, base, exponent):
        if exponent.is_number:
            e = complex(exponent)
            if e.imag or abs(e.real) > MAX_EXPONENT:
                raise self.fail(node, f"exponent {exponent} out of range (a plain-number "
                                      f"exponent is real with |exponent| <= {MAX_EXPONENT})")
            if base.is_number:
                b = abs(complex(base))
                if b != 0 and abs(e.real * math.log10(b)) > math.log10(MAX_MAGNITUDE):
                    raise self.fail(node, f"value out of range (|value| > {MAX_MAGNITUDE:g} "
                                          "or below its inverse)")
                if b == 0 and e.real < 0:
                    raise self.fail(node, "division by zero")
        return sp.Pow(base, exponent)

    def constant(self, node):
        """A number literal, finite and within MAX_MAGNITUDE."""
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(node, f"only numbers are allowed as constants, not "
                                  f"{type(value).__name__} {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(node, "number out of range (not finite as a double)")
        if isinstance(value, int) and abs(value) > MAX_MAGNITUDE:
            raise self.fail(node, f"number out of range (|value| > {MAX_MAGNITUDE:g})")
        return sp.Integer(value) if isinstance(value, int) else sp.Float(value)

    def name(self, node):
        """A declared parameter or a constant (pi, E); a bare function name is refused."""
        name = node.id
        if name in self.symbols:
            return self.symbols[name]
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name in FUNCTIONS or name in FUNCTION_ALIASES:
            raise self.fail(node, f"'{name}' is a function: call it, e.g. {name}(x)")
        raise UnknownName(name, self.fail(node, f"unknown parameter '{name}'"))

    def call(self, node, depth):
        func = node.func
        if not isinstance(func, ast.Name):
            raise self.fail(node, "only calls of the listed functions are allowed "
                                  f"({', '.join(FUNCTIONS)})")
        name = FUNCTION_ALIASES.get(func.id, func.id)
        if name not in FUNCTIONS:
            raise self.fail(node, f"unknown function '{func.id}'"
                                  f"{did_you_mean(func.id, FUNCTIONS)}; allowed: "
                                  f"{', '.join(FUNCTIONS)}")
        if node.keywords:
            raise self.fail(node, f"'{name}' takes positional arguments only")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(node, "starred arguments not allowed")
        fn, counts = FUNCTIONS[name]
        if len(node.args) not in counts:
            raise self.fail(node, f"'{name}' takes {' or '.join(map(str, counts))} "
                                  f"argument{'s' if counts != (1,) else ''}, got {len(node.args)}")
        return fn(*[self.build(a, depth + 1) for a in node.args])


class UnknownName(ExpressionError):
    """An expression names something that is not a declared parameter."""

    def __init__(self, name, error):
        super().__init__(error.args[0])
        self.name = name


def numeric_value(expr: sp.Expr, values: dict) -> complex:
    """``expr`` evaluated with ``values`` (symbol -> number) as a Python complex; raises
    :class:`ExpressionError` when it has no finite value (or stays symbolic)."""
    try:
        v = complex(sp.N(expr.xreplace(values)))
    except (TypeError, ValueError, OverflowError, ZeroDivisionError):
        raise ExpressionError("has no finite numeric value with the parameter defaults") from None
    if not (math.isfinite(v.real) and math.isfinite(v.imag)):
        raise ExpressionError(f"evaluates to {v.real if not v.imag else v} with the parameter "
                              "defaults; expected a finite number")
    return v


def evaluate(text: str, values: dict) -> float:
    """The real value of an expression text (e.g. the ``str()`` of a SymPy expression kept in
    a compiled model's metadata) with ``values`` (parameter name -> number)."""
    symbols = {n: sp.Symbol(n, real=True) for n in values}
    expr = parse_expression(str(text), symbols)
    return numeric_value(expr, {symbols[n]: sp.Float(float(v)) for n, v in values.items()}).real


# ---------------------------------------------------------------------------------------
# Names
# ---------------------------------------------------------------------------------------
IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
MAX_NAME_LENGTH = 64
C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum
extern float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary complex
imaginary bool true false NULL""".split())
CYTHON_KEYWORDS = frozenset("""cdef cpdef ctypedef cimport include DEF IF ELIF ELSE nogil gil
extern inline public readonly api struct union enum fused object size_t Py_ssize_t
""".split())
#: The generated code's own namespace. Every model name is printed with a prefix of its kind
#: (parameters p_<name>, coordinates q_/u_/ud_<name>, loads kg_table_<name>); the kernels'
#: own identifiers start with kg_/KG_, and the derivation's temporary joint with kgjoint.
RESERVED_PREFIXES = ("_", "kg_", "KG_", "kgjoint")
#: Parameters appear as bare SymPy symbols beside the derivation's own: CSE temporaries
#: x<digits>, coordinate symbols q_/u_/ud_<name>, the rod models' tip_/W_/Wd_ locals.
PARAMETER_PREFIXES = ("p_", "q_", "u_", "ud_", "tip_", "W_", "Wd_")
RESERVED_PATTERN = re.compile(r"x[0-9]+\Z")
RESERVED_NAMES = frozenset({"ground", "ground_acceleration"})
PARAMETER_RESERVED_NAMES = frozenset({"t", "pi", "E", "I", "inputs", "GROUND_ACC"}
                                     | set(FUNCTIONS) | set(FUNCTION_ALIASES))


def name_problem(name, parameter: bool = False) -> str | None:
    """Why ``name`` cannot name something in a model (it becomes part of C, Cython and
    Python identifiers and file names), or None if it can. ``parameter``: the stricter rules
    of parameter names, which stand bare in the equations."""
    if not isinstance(name, str):
        return f"expected a name (text), got {type(name).__name__} {shown_text(str(name))}"
    if not IDENTIFIER.match(name):
        return (f"{shown_text(name)} is not a name: use letters, digits and '_', not starting "
                "with a digit")
    if len(name) > MAX_NAME_LENGTH:
        return f"name is {len(name)} characters long; at most {MAX_NAME_LENGTH}"
    if keyword.iskeyword(name) or keyword.issoftkeyword(name) or name in C_KEYWORDS \
            or name in CYTHON_KEYWORDS:
        return f"'{name}' is a C, Cython or Python keyword"
    if name in RESERVED_NAMES or (parameter and name in PARAMETER_RESERVED_NAMES):
        return f"'{name}' is reserved (time, constants, functions and inputs of the equations)"
    prefixes = RESERVED_PREFIXES + (PARAMETER_PREFIXES if parameter else ())
    if name.startswith(prefixes) or (parameter and RESERVED_PATTERN.match(name)):
        return (f"'{name}' is in the generated code's own namespace (names starting with "
                f"{', '.join(prefixes)}{' or of the form x<digits>' if parameter else ''}); "
                f"rename it, e.g. '{_suggest(name)}'")
    return None


def _suggest(name: str) -> str:
    if RESERVED_PATTERN.match(name):
        return f"x_{name[1:]}"
    base = name.lstrip("_")
    for pre in RESERVED_PREFIXES + PARAMETER_PREFIXES:
        if base.startswith(pre) and pre != "_":
            base = base[len(pre):] + "_" + pre.rstrip("_")
            break
    return base if base and IDENTIFIER.match(base) else "my_" + name.strip("_")


def shown_text(text: str) -> str:
    """A printable, bounded rendering of untrusted text for an error message."""
    s = repr(text)
    return s if len(s) <= 70 else s[:67] + "...'"


# ---------------------------------------------------------------------------------------
# Free text: checked when read, escaped for each target it reaches
# ---------------------------------------------------------------------------------------
MAX_UNIT_LENGTH = 40
UNIT = re.compile(r"[\w \^*/.()%+\-·°'²³⁻¹µΩ]*\Z")


def unit_problem(unit) -> str | None:
    """Why a parameter's unit text is not accepted, or None."""
    if not isinstance(unit, str):
        return f"a unit is a text such as \"N m/rad\", got {type(unit).__name__}"
    if len(unit) > MAX_UNIT_LENGTH:
        return f"unit is {len(unit)} characters long; at most {MAX_UNIT_LENGTH}"
    if not UNIT.match(unit) or "*/" in unit or "/*" in unit:
        return (f"unit {shown_text(unit)} may use letters, digits, spaces and ^ * / . ( ) % + - "
                "(no quotes, backslashes, ';' or comment marks)")
    return None


def text_problem(text, what: str, limit: int = 2000) -> str | None:
    """Why a free text (a description, a doc string) is not accepted, or None."""
    if not isinstance(text, str):
        return f"{what} must be a text, got {type(text).__name__}"
    if len(text) > limit:
        return f"{what} is {len(text)} characters long; at most {limit}"
    bad = [c for c in text if (ord(c) < 32 and c not in "\n\t") or 0x7f <= ord(c) < 0xa0
           or c in "\u2028\u2029"]
    if bad:
        return f"{what} contains the control character {bad[0]!r}"
    return None


def c_comment(text: str) -> str:
    """``text`` safe inside a C block comment on one line."""
    text = " ".join(str(text).split())
    return text.replace("*/", "* /").replace("/*", "/ *").replace("\\", "/")


def python_comment(text: str) -> str:
    """``text`` safe as the rest of a Python ``#`` comment line."""
    return " ".join(str(text).split())


def docstring_text(text: str) -> str:
    """``text`` safe inside a triple-quoted Python (and Cython) docstring: backslashes and
    quotes escaped, control characters dropped, so nothing ends the string early."""
    out = []
    for c in str(text):
        if c == "\\":
            out.append("\\\\")
        elif c == '"':
            out.append('\\"')
        elif c == "\n" or c == "\t" or ord(c) >= 32 and not 0x7f <= ord(c) < 0xa0 \
                and c not in "\u2028\u2029":
            out.append(c)
    return "".join(out)


def safe_file_label(path) -> str:
    """The basename of a model file, reduced to ``[A-Za-z0-9._+-]`` (at most 80 characters),
    for provenance comments in generated code."""
    name = re.split(r"[\\/]", str(path))[-1]
    label = re.sub(r"[^A-Za-z0-9._+\-]", "_", name)[:80]
    return label or "_"
