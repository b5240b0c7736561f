"""A model file is data, never code: every expression field, text field and name of a hostile
model file is refused with a ModelError (or made harmless), and nothing it says executes."""
import ast
import copy
import json
import time

import pytest

from kanegen.codegen import render
from kanegen.derive.kane import derive
from kanegen.errors import ModelError
from kanegen.model import model_from_dict, read_model, to_toml
from kanegen.model.expressions import (
    ExpressionError,
    c_comment,
    docstring_text,
    parse_expression,
    safe_file_label,
)

# one rigid model using every expression field, and one rod model for the rod fields
RIGID = {
    "name": "probe", "description": "every field",
    "parameters": {"m": {"value": 1.0, "unit": "kg"}, "l": 1.0, "g": 9.81, "k": 10.0},
    "gravity": [0, 0, "-g"],
    "body": [
        {"name": "arm", "parent": "ground", "joint": "revolute", "axis": "y",
         "location": [0, 0, "0*l"], "orientation": [0, "0*l", 0], "mass": "m",
         "mass_centre": [0, 0, "-l/2"], "inertia": ["m*l**2/12", "m*l**2/12", "0.01"],
         "dof": {"arm_ry": {"stiffness": "k", "damping": "0.1*k", "rest": "0*l",
                            "cubic_stiffness": "k", "friction": "0.1",
                            "friction_velocity": "0.01"}}},
        {"name": "spinner", "parent": "arm", "joint": "revolute", "axis": "z", "mass": "m",
         "inertia": [0.1, 0.1, 0.1],
         "dof": {"spinner_rz": {"prescribed": {"type": "constant_rate", "rate": "2*l"}}}},
    ],
    "load": [{"name": "F", "body": "arm", "point": [0, 0, "-l"], "direction": "x",
              "law": {"type": "harmonic", "amplitude": "m", "frequency": "l", "phase": 0}}],
    "ground_motion": {"direction": "z",
                      "acceleration": {"type": "sweep", "amplitude": "g", "f_start": 1,
                                       "f_end": "2*l", "duration": "l"}},
    "generalized_force": [{"name": "drag", "coordinate": "arm_ry",
                           "expression": "-0.1*k*abs(u)*u - m*q**3", "description": "probe"}],
}
ROD = {
    "name": "rodprobe", "parameters": {"L": 1.0, "rho": 7800.0},
    "rod": [{"name": "rod1", "length": "L", "density": "rho", "area": "1e-4", "young": "2e11",
             "damping": "0", "offset": "0", "modes": 2,
             "rotation": {"type": "spin_up", "rate": "L", "duration": "L"}}],
}

RIGID_FIELDS = [
    ("gravity", 2), ("body", 0, "location", 2), ("body", 0, "orientation", 1),
    ("body", 0, "mass"), ("body", 0, "mass_centre", 2), ("body", 0, "inertia", 0),
    ("body", 0, "dof", "arm_ry", "stiffness"), ("body", 0, "dof", "arm_ry", "damping"),
    ("body", 0, "dof", "arm_ry", "rest"), ("body", 0, "dof", "arm_ry", "cubic_stiffness"),
    ("body", 0, "dof", "arm_ry", "friction"), ("body", 0, "dof", "arm_ry", "friction_velocity"),
    ("body", 1, "dof", "spinner_rz", "prescribed", "rate"),
    ("load", 0, "point", 2), ("load", 0, "law", "amplitude"), ("load", 0, "law", "frequency"),
    ("load", 0, "law", "phase"),
    ("ground_motion", "acceleration", "amplitude"), ("ground_motion", "acceleration", "f_end"),
    ("ground_motion", "acceleration", "duration"), ("parameters", "l"),
    ("generalized_force", 0, "expression"),
]
ROD_FIELDS = [("rod", 0, k) for k in ("length", "density", "area", "young", "damping", "offset")]
ROD_FIELDS += [("rod", 0, "rotation", "rate"), ("rod", 0, "rotation", "duration")]


def with_value(base, path, value):
    data = copy.deepcopy(base)
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return data


def test_base_models_are_valid():
    assert model_from_dict(copy.deepcopy(RIGID)).coordinates == ["arm_ry"]
    assert model_from_dict(copy.deepcopy(ROD)).coordinates == ["rod1_u1", "rod1_u2"]


INJECTIONS = [
    "m + 0*__import__('pathlib').Path('{sentinel}').write_text('x')",
    "(lambda: __import__('os').system('touch {sentinel}'))()",
    "open('{sentinel}', 'w').write('x')",
    "m.__class__.__mro__",
    "[c for c in ().__class__.__base__.__subclasses__()][0]",
    "getattr(m, 'x')",
    "exec('open(\"{sentinel}\", \"w\")')",
    "sin(x=m)", "sin(*[m])", "'{sentinel}'", "m if m else l", "m[0]", "besselj(0, m)",
    "Symbol('a')", "m; import os", "m or open('{sentinel}', 'w')",
]


@pytest.mark.parametrize("path", RIGID_FIELDS + ROD_FIELDS, ids=lambda p: ".".join(map(str, p)))
def test_injection_in_every_expression_field_is_refused(path, tmp_path):
    sentinel = tmp_path / "PWNED"
    base = ROD if path[0] == "rod" else RIGID
    for attack in INJECTIONS:
        data = with_value(base, path, attack.replace("{sentinel}", str(sentinel)))
        with pytest.raises(ModelError) as info:
            model_from_dict(data, "hostile.toml")
        msg = str(info.value)
        assert "hostile.toml" in msg and "\n" not in msg
        assert not sentinel.exists(), f"{attack!r} in {path} executed"


def test_injection_from_a_file_names_the_file_body_and_key(tmp_path):
    sentinel = tmp_path / "PWNED"
    data = with_value(RIGID, ("body", 0, "mass"),
                      f"m + 0*__import__('pathlib').Path('{sentinel}').write_text('x')")
    path = tmp_path / "model.toml"
    path.write_text(to_toml(data))
    with pytest.raises(ModelError) as info:
        read_model(path)
    msg = str(info.value)
    assert str(path) in msg and "body 'arm'" in msg and "key 'mass'" in msg
    assert "__import__" in msg       # points at the offending part
    assert not sentinel.exists()


@pytest.mark.parametrize("text, needle", [
    ("9**9**9", "exponent"), ("10**400", "out of range"), ("1e400", "out of range"),
    ("1j", "numbers"), ("nan", "unknown parameter"), ("m/0", "division by zero"),
    ("sqrt(-m)", "complex"), ("log(0*m)", "finite"), ("m^2", r"\*\*"), ("x" * 1200, "characters"),
    ("-(" * 40 + "m" + ")" * 40, "nested"), ("exp(exp(exp(m*100)))", "finite|out of range"),
])
def test_values_that_would_fail_later_are_refused_when_read(text, needle):
    import re
    t0 = time.perf_counter()
    with pytest.raises(ModelError) as info:
        model_from_dict(with_value(RIGID, ("body", 0, "mass"), text))
    assert time.perf_counter() - t0 < 2.0
    assert re.search(needle, str(info.value)), str(info.value)


@pytest.mark.parametrize("path, value, needle", [
    (("load", 0, "law"), {"type": "table", "t": [0, 1], "value": [0, float("nan")]}, "finite"),
    (("load", 0, "law"), {"type": "table", "t": [0, float("inf")], "value": [0, 1]}, "finite"),
    (("load", 0, "law"), {"type": "table", "t": [0, "1"], "value": [0, 1]}, "finite"),
    (("load", 0, "law", "frequency"), -1.0, ">= 0"),
    (("ground_motion", "acceleration", "duration"), 0, "> 0"),
    (("body", 0, "mass"), None, "expected a number"),
    (("body", 0, "mass"), float("nan"), "finite"),
    (("body", 0, "mass"), 1e300, "finite"),
    (("body", 0, "mass"), [1, 2], "expected a number"),
    (("parameters", "k"), "1", "finite number"),
    (("parameters", "k"), float("inf"), "finite number"),
])
def test_bad_values(path, value, needle):
    with pytest.raises(ModelError) as info:
        model_from_dict(with_value(RIGID, path, value))
    assert needle in str(info.value), str(info.value)


def test_output_point_must_be_finite():
    data = copy.deepcopy(RIGID)
    data["output"] = [{"name": "acc", "body": "arm", "point": [0, 0, float("nan")]}]
    with pytest.raises(ModelError, match="finite"):
        model_from_dict(data)


BAD_NAMES = ['a"b', "a*/b", "a\nb", "#include", "../x", "x/../../y", "ñame", "π", "for", "int",
             "class", "cdef", "lambda", "match", "kg_tree", "kgjoint0", "_private", "__import__",
             "ground", "a" * 65, "", "1abc", "a-b", "a b", "a\u2028b"]
# names that stand bare beside the derivation's own symbols: refused for parameters only
BAD_PARAMETER_NAMES = ["x0", "x17", "q_arm_ry", "u_arm", "ud_x", "p_m", "t", "pi", "sin",
                       "tip_U_rod1", "W_rod1", "inputs", "GROUND_ACC"]


@pytest.mark.parametrize("where", ["model", "parameter", "body", "coordinate", "load", "output"])
def test_names_are_checked_identifiers(where):
    for bad in BAD_NAMES + (BAD_PARAMETER_NAMES if where == "parameter" else []):
        data = copy.deepcopy(RIGID)
        if where == "model":
            data["name"] = bad
        elif where == "parameter":
            data["parameters"][bad] = 1.0
        elif where == "body":
            data["body"][1]["name"] = bad
        elif where == "coordinate":
            data["body"][0]["coordinates"] = [bad]
            data["body"][0]["dof"] = {}
        elif where == "load":
            data["load"][0]["name"] = bad
        else:
            data["output"] = [{"name": bad, "body": "arm"}]
        with pytest.raises(ModelError) as info:
            model_from_dict(data, "names.toml")
        assert "\n" not in str(info.value), (where, bad)


@pytest.mark.parametrize("mutate, needle", [
    (lambda d: d["load"].append(dict(d["load"][0])), "already used by a load"),
    (lambda d: d["load"][0].update(name="arm_ry"), "already used by a coordinate"),
    (lambda d: d["load"][0].update(name="m"), "already used by a parameter"),
    (lambda d: d["parameters"].update(arm=1.0), "already used by a parameter"),
    (lambda d: d.update(output=[{"name": "F", "body": "arm"}]), "already used by a load"),
    (lambda d: d["body"][0].update(joint="dofs", dofs=["tz", "tz"], dof={}), "repeats"),
    (lambda d: d["body"][0].update(joint="dofs", dofs=["tx", "ty", "tx"], dof={}), "repeats"),
    (lambda d: d["body"][0].update(joint="dofs", dofs=["rz", "tz", "rz"], dof={}), "repeats"),
])
def test_names_are_unique_and_joints_not_degenerate(mutate, needle):
    data = copy.deepcopy(RIGID)
    mutate(data)
    with pytest.raises(ModelError, match=needle):
        model_from_dict(data)


def test_names_like_the_generated_code_s_are_harmless_outside_parameters():
    """A body 'tip' (coordinates tip_ry), a load 'x0', an output 'p_out': every such name is
    printed with its kind's prefix, so they are accepted and reach no generated identifier
    bare; the kernels are the same as with plain names."""
    data = copy.deepcopy(RIGID)
    data["body"][0]["name"] = "tip"
    data["body"][0]["dof"] = {"tip_ry": data["body"][0]["dof"]["arm_ry"]}
    data["body"][1]["parent"] = "tip"
    data["load"][0].update(name="x0", body="tip")
    data["output"] = [{"name": "p_out", "body": "tip"}]
    data["generalized_force"][0]["coordinate"] = "tip_ry"
    files = render(derive(model_from_dict(data)))
    plain = render(derive(model_from_dict(copy.deepcopy(RIGID))))
    code = files["probe_model.h"].replace("tip", "arm")
    ref = plain["probe_model.h"]
    import re
    strip = lambda text: re.sub(r"/\*.*?\*/", "", text, flags=re.S)   # noqa: E731
    assert strip(code) == strip(ref)
    assert "x0" in files["probe.h"] and "x0 =" not in strip(files["probe.h"] + files["probe.c"])


def test_a_rotation_between_repeats_is_a_real_joint():
    data = copy.deepcopy(RIGID)
    data["body"][0].update(joint="dofs", dofs=["tz", "ry", "tz"], dof={})
    data.pop("generalized_force")
    assert len(model_from_dict(data).coordinates) == 3


@pytest.mark.parametrize("unit", ['kg */ extern int system(const char *); system("touch x"); /*',
                                  'kg"', "kg\\n", "kg\n", "N" * 50, 3])
def test_hostile_units_are_refused(unit):
    data = with_value(RIGID, ("parameters", "m"), {"value": 1.0, "unit": unit})
    with pytest.raises(ModelError, match="unit"):
        model_from_dict(data)


def test_free_text_reaches_generated_code_escaped(tmp_path):
    """The description lands in metadata.json (JSON, read as data), the file name in the
    comments of the C and in the provenance: neither can end a string or a comment."""
    desc = 'ends """ here\nimport os; os.system("touch PWNED")\n\\ and a trailing quote"'
    data = copy.deepcopy(RIGID)
    data["description"] = desc
    data["generalized_force"][0]["description"] = desc     # metadata.json only, never the C
    path = tmp_path / 'evil\nimport os\nos.system("touch PWNED") *.toml'
    path.write_text(to_toml(data))
    files = render(derive(read_model(path)))
    init = ast.parse(files["__init__.py"])
    assert [type(n).__name__ for n in init.body] == ["Expr", "ImportFrom", "Assign"]
    meta = json.loads(files["metadata.json"])
    assert meta["description"] == desc
    assert meta["generalized_forces"][0]["description"] == desc
    label = meta["provenance"]["source"]
    assert label.startswith("evil_import_os_os.system__touch_PWNED") and '"' not in label
    for fname, text in files.items():
        if fname.endswith((".c", ".h", ".py", ".txt")):
            assert "import os" not in text, fname
    assert f"kanegen generate {label}" in files["probe.h"]


def test_escapers():
    assert "*/" not in c_comment("a */ b /* c")
    assert '"""' not in docstring_text('a """ b')
    assert docstring_text('x"').endswith('\\"')
    assert safe_file_label("/tmp/a b\n../c.toml") == "c.toml"
    assert safe_file_label("we ird\n.toml") == "we_ird_.toml"


def test_expression_reader_builds_the_same_sympy_expressions():
    import sympy as sp
    syms = {n: sp.Symbol(n, real=True) for n in ("m", "l")}
    for text in ["-l/2", "m*l**2/12", "2*m/3", "sqrt(3)/2*l", "atan2(l, m)", "abs(m) + sign(l)",
                 "min(m, l) - max(m, l, 1)", "exp(-l) * cos(pi*m)", "E**l", "0.1*m", "l**0.5",
                 "+m - -l"]:
        assert parse_expression(text, syms) == sp.parse_expr(
            text.replace("abs", "Abs").replace("min", "Min").replace("max", "Max"),
            local_dict=syms), text
    with pytest.raises(ExpressionError):
        parse_expression("sin", syms)


# ---------------------------------------------------------------------------------------
# Fuzzing: the readers end in success or in their own error, never another exception or a hang
# ---------------------------------------------------------------------------------------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

TOKENS = ["m", "l", "g", "k", "pi", "E", "x", "1", "0", "2.5", "1e308", "9", "-", "+", "*", "/",
          "**", "(", ")", ",", "sin", "atan2", "min", "sqrt", "log", "abs", ".", "[", "]", "'",
          "lambda", ":", "__class__", "=", " ", "j", "^", "%", "@", "if", "else", "not", "<"]
FUZZ = settings(max_examples=150, deadline=2000, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.one_of(st.text(max_size=80), st.lists(st.sampled_from(TOKENS), max_size=30).map("".join)))
def test_fuzz_expression_reader(text):
    import sympy as sp
    syms = {n: sp.Symbol(n, real=True) for n in "mlgk"}
    try:
        assert isinstance(parse_expression(text, syms), sp.Expr)
    except ExpressionError:
        pass


TOML_VALUES = st.recursive(
    st.one_of(st.booleans(), st.integers(min_value=-2 ** 63, max_value=2 ** 63 - 1),
              st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20),
              st.sampled_from(["m", "-l/2", "9**9**9", "x", "revolute", "ground", "arm", "z",
                               "harmonic", "table", "1e400", "__import__('os')"])),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(
        st.sampled_from(["type", "value", "t", "rate", "amplitude", "unit", "x"]), children,
        max_size=3),
    max_leaves=8)
FIELDS = RIGID_FIELDS + [("name",), ("description",), ("effects",), ("body", 0, "joint"),
                         ("body", 0, "axis"), ("body", 0, "name"), ("body", 0, "parent"),
                         ("body", 0, "coordinates"), ("body", 0, "dof"), ("body", 0, "inertia"),
                         ("body", 1, "dof", "spinner_rz", "prescribed"), ("load", 0, "law"),
                         ("load", 0, "direction"), ("load", 0, "frame"), ("load", 0, "kind"),
                         ("load", 0, "body"), ("ground_motion",), ("gravity",), ("parameters",),
                         ("parameters", "m"), ("body", 0, "sequence"), ("output",),
                         ("generalized_force",), ("generalized_force", 0, "name"),
                         ("generalized_force", 0, "coordinate"),
                         ("generalized_force", 0, "description")]


@FUZZ
@given(st.sampled_from(FIELDS), TOML_VALUES)
def test_fuzz_model_reader(path, value):
    try:
        model_from_dict(with_value(RIGID, path, value), "fuzz.toml")
    except ModelError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=40, deadline=2000, derandomize=True)
@given(st.sampled_from(ROD_FIELDS + [("rod", 0, "modes"), ("rod", 0, "shape"), ("rod", 0, "base"),
                                     ("rod", 0, "fields"), ("rod", 0, "rotation")]), TOML_VALUES)
def test_fuzz_rod_reader(path, value):
    try:
        model_from_dict(with_value(ROD, path, value), "fuzz.toml")
    except ModelError as exc:
        assert "\n" not in str(exc)
