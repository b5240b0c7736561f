"""Every subcommand, given bad arguments, says so in one line and exits non-zero: no
traceback, no hang, no NaN printed as a result."""
import json

import pytest

from kanegen.cli import main

HOSTILE_MODEL = """name = "hostile"
[parameters]
m = 1.0
[[body]]
name = "arm"
parent = "ground"
joint = "revolute"
mass = "m + 0*__import__('os').system('touch PWNED')"
"""


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:         # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture
def files(tmp_path):
    (tmp_path / "hostile.toml").write_text(HOSTILE_MODEL)
    (tmp_path / "model.toml").write_text("name = 'x'\n")
    (tmp_path / "data.csv").write_text("t,bob_ry\n0,0\n")
    (tmp_path / "plain.txt").write_text("mine")
    (tmp_path / "plain.png").write_text("mine")
    return tmp_path


BAD = [
    "simulate pendulum --t 0 nan", "simulate pendulum --t 5 0", "simulate pendulum --t 0 inf",
    "simulate pendulum --samples 0", "simulate pendulum --samples -3",
    "simulate pendulum --x0 theta1", "simulate pendulum --x0 bob_ry=abc",
    "simulate pendulum --x0 theta1=0.1", "simulate pendulum --method FOO",
    "simulate pendulum --param m=-1", "simulate pendulum --param m=0",
    "simulate pendulum --param mass=1", "simulate pendulum --param m=nan",
    "simulate pendulum --param =1", "simulate pendulum --csv {d}/model.toml",
    "simulate pendulum --plot {d}/data.csv", "simulate pendulum --plot {d}/plain.png",
    "simulate pendulum --csv {d}/data.csv/x.csv", "simulate pendulum --csv ''",
    "frf pendulum --input force:bob:x --output bob_ry --f 1:nan:5",
    "frf pendulum --input force:bob:x --output bob_ry --f 5:1:10",
    "frf pendulum --input force:bob:x --output bob_ry --f 1:2:x",
    "frf pendulum --input force:bob:x --output bob_ry --f 0:1:1",
    "frf pendulum --input force:bob:x --output bob_ry --param m=0",
    "frf pendulum --input nothing --output bob_ry",
    "modes pendulum --count 0", "modes pendulum --param l=nan", "modes pendulum --param m=0",
    "generate pendulum --out ''", "generate pendulum --out {d}/plain.txt",
    "generate no_such_model", "generate {d}/hostile.toml --out {d}/gen",
    "build no_such_model", "build {d}/model.toml",
    "info {d}/hostile.toml", "info {d}/no_such.toml", "info",
    "compare pendulum {d}/no_such.csv", "compare pendulum {d}/data.csv",
    "compare pendulum {d}/plain.txt", "compare pendulum {d}/data.csv --param m=-1",
    "diagnose pendulum {d}/data.csv --candidates nonsense",
    "diagnose pendulum {d}/data.csv --report {d}/r",
    "add-effect pendulum not_an_effect --no-build", "add-effect pendulum gravity --param g=nan",
    "check no_such_model",
    "reduce pendulum --input force:bob:x --output bob_ry --order 2 --f 1:0:3",
    "reduce pendulum --input force:bob:x --output bob_ry --order 2 --match a,b",
    "reduce pendulum --input force:bob:x --output bob_ry --order 2 --vary m=-1",
    "reduce double_pendulum --input force:lower@0,0,-1:x --output theta2 --order 2 --vary m1=nan",
    "reduce double_pendulum --input force:lower@0,0,-1:x --output theta2 --order 2 --match nan,1",
    "no_such_command", "simulate",
]


@pytest.mark.parametrize("command", BAD)
def test_bad_arguments_give_one_line(command, files, capsys, monkeypatch):
    import shlex
    monkeypatch.chdir(files)
    code, out, err = run(shlex.split(command.replace("{d}", str(files))), capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code not in (0, None), (command, out, err)
    assert len(lines) == 1 and "Traceback" not in err, (command, err)
    assert "error:" in lines[0] and "internal error" not in lines[0], (command, err)
    assert not (files / "PWNED").exists()
    assert (files / "plain.txt").read_text() == (files / "plain.png").read_text() == "mine"


def test_json_never_holds_nan():
    from kanegen.cli.common import to_json
    text = to_json({"a": float("nan"), "b": [1.0, float("inf")], "c": 1j})
    data = json.loads(text)
    assert data["a"] is None and data["b"] == [1.0, None] and data["c"] == [0.0, 1.0]
    assert any("a: nan" in n for n in data["nulls"])


def test_full_initial_state_needs_no_equilibrium(tmp_path, capsys, build_model):
    """A body in free fall has no static equilibrium; with every coordinate given it still
    simulates."""
    from kanegen.simulation import simulate
    model = build_model("""name = "falling"
effects = ["large_motion", "gravity"]
gravity = [0, 0, -9.81]
[parameters]
m = 1.0
[[body]]
name = "stone"
parent = "ground"
joint = "prismatic"
axis = "z"
mass = "m"
""", "falling")
    res = simulate(model, (0, 1), x0={"stone_tz": 0.0}, t_eval=[0, 1])
    assert abs(res.q[-1, 0] + 9.81 / 2) < 1e-6     # closed form: z = -g t^2 / 2


def test_a_stiff_undamped_mode_is_refused_with_its_numbers():
    """A light arm on a very stiff spring (158 kHz, damping ratio 5e-5): millions of steps
    over 5 s, refused up front; the same mode with damping that kills it quickly runs."""
    import numpy as np

    from kanegen.errors import InputError
    from kanegen.simulation import check_integrable

    class Named:
        name = "stiff_arm"

    w, zeta = 2 * np.pi * 158e3, 5e-5
    jac = np.array([[0, 1], [-w ** 2, -2 * zeta * w]])
    with pytest.raises(InputError, match=r"1\.58e\+05 Hz, damping ratio 5e-05.*steps over 5 s"):
        check_integrable(Named(), jac, (0, 5))
    check_integrable(Named(), np.array([[0, 1], [-w ** 2, -2 * 0.2 * w]]), (0, 5))
    check_integrable(Named(), jac, (0, 1e-3))


@pytest.mark.parametrize("effect", ["centrifugal", "coriolis"])
def test_a_compiled_effect_on_a_model_without_rotation_quotes_the_file_syntax(
        effect, tmp_path, capsys, monkeypatch):
    """The error shows the model-file text to write, single braces as TOML has them."""
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["add-effect", "double_pendulum", effect, "--no-build"], capsys)
    assert code == 1 and len(err.strip().splitlines()) == 1, err
    assert "'prescribed = { type = \"constant_rate\", ... }'" in err and "{{" not in err, err
    assert not list(tmp_path.iterdir())


def test_no_message_text_has_doubled_braces_outside_an_f_string(repo):
    """'{{' in a plain string (a continuation line of an f-string message) prints as is."""
    import io
    import re
    import tokenize
    found = []
    for path in sorted((repo / "kanegen").rglob("*.py")):
        for tok in tokenize.tokenize(io.BytesIO(path.read_bytes()).readline):
            if tok.type != tokenize.STRING:
                continue
            prefix = re.match(r"[A-Za-z]*", tok.string).group().lower()
            if "f" not in prefix and not tok.string[len(prefix):].startswith(('"""', "'''")) \
                    and ("{{" in tok.string or "}}" in tok.string):
                found.append(f"{path.relative_to(repo)}:{tok.start[0]}: {tok.string}")
    assert not found, found


PARAMETER_ERRORS = [
    ("modes double_pendulum --param m1=-1",
     ["body 'upper'", "key 'mass'", "mass must be >= 0 kg, got -1", "m1 = -1 kg"]),
    ("modes double_pendulum --param m2=0",
     ["body 'lower'", "zero mass with m2 = 0 kg", "singular mass matrix"]),
    ("frf double_pendulum --input force:lower:x --output theta2 --param m1=0 m2=0",
     ["body 'upper'", "m1 = 0 kg, m2 = 0 kg", "zero mass"]),
    ("frf human13 --input ground_acceleration --output head.acceleration.z --param "
     "I_head_x=100", ["body 'head'", "key 'inertia'", "triangle inequality", "I_head_x = 100"]),
    ("modes human13 --param I_head_x=-0.1",
     ["body 'head'", "negative principal moment", "I_head_x = -0.1 kg m^2"]),
    ("modes rod_chain2 --param l1=-1",
     ["body 'rod1'", "key 'length'", "'length' must be > 0 (m), got -1", "l1 = -1 m"]),
    ("modes rod_chain2 --param A=-1e-4",
     ["body 'rod1'", "mass must be >= 0", "A = -0.0001 m^2"]),
]


@pytest.mark.parametrize("command, words", PARAMETER_ERRORS)
def test_parameter_overrides_are_checked_as_the_model_file_is(command, words, capsys):
    """--param values meet the model file's checks: one line naming the model, the body, the
    key, the parameter given and what is expected."""
    code, out, err = run(command.split(), capsys)
    assert code == 1 and not out and len(err.strip().splitlines()) == 1, (command, err)
    assert err.startswith("kanegen: error: model '"), err
    for w in words:
        assert w in err, (w, err)


def test_a_negative_mass_given_to_simulate_is_refused_at_once():
    """It hung (the integration of a negative mass): now refused before integrating."""
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "kanegen", "simulate", "double_pendulum",
                           "--param", "m1=-1"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "body 'upper'" in proc.stderr and "m1 = -1 kg" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_parameter_overrides_raise_model_error_in_the_python_api():
    import numpy as np

    import kanegen
    from kanegen.analysis.response import frf
    from kanegen.errors import ModelError
    model = kanegen.load("double_pendulum")
    for call in (lambda: model.param_vector({"m1": -1.0}),
                 lambda: kanegen.simulate(model, (0, 1), params={"m1": -1.0}),
                 lambda: model.linearize(p={"m2": 0.0}),
                 lambda: frf(model, np.linspace(0.1, 2, 5), "force:lower:x", "theta2",
                             p={"m1": -2.0})):
        with pytest.raises(ModelError, match="body '(upper|lower)'") as info:
            call()
        assert info.value.key == "mass" and info.value.body in ("upper", "lower")
    assert model.param_vector({"m1": 2.0})[0] == 2.0            # a valid value passes
    assert model.param_vector({"g": -9.81})[4] == -9.81         # no rule on gravity


def test_add_effect_values_meet_the_model_file_checks(tmp_path, capsys, monkeypatch):
    """The file it would write is named (not its temporary twin), and nothing is left."""
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["add-effect", "pendulum", "viscous_damping", "--param", "m=-1",
                          "-o", "neg.toml", "--no-build"], capsys)
    assert code == 1 and len(err.strip().splitlines()) == 1, err
    assert err.startswith("kanegen: error: neg.toml: body 'bob': key 'mass': mass must be >= 0")
    assert "neg.toml was not written" in err and not list(tmp_path.iterdir())


@pytest.mark.parametrize("command", [["modes"], ["frf", "--input", "F", "--output",
                                                 "rod2_u1", "--f", "10:100:5"]])
def test_modes_and_frf_refuse_rods_turning_relative_to_each_other(command, capsys):
    """Issue 16 item 8: with the second rod turning relative to the first, the small-oscillation
    equations are periodic in time; modes and frf refuse, as the receptance does, instead of
    printing the modes of one frozen instant."""
    from kanegen.cli import main
    assert main(command[:1] + ["rod_chain2", "--param", "omega2=50"] + command[1:]) == 1
    err = capsys.readouterr().err.strip()
    assert "turn relative to each other" in err and "\n" not in err
    assert main(command[:1] + ["rod_chain2"] + command[1:]) == 0    # rod 1 alone spins: fine
