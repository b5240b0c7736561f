"""diagnose on data with a hidden effect: the effect ranks first, its parameter is recovered,
the error falls to the noise level; negative controls (adequate, refit); --apply."""
import json

import numpy as np
import pytest

import kanegen
from kanegen.diagnose import apply_candidate, diagnose
from kanegen.errors import InputError

BASE = """
name = "osc"
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 800.0, unit = "N/m" }
c = { value = 2.0, unit = "N s/m" }
[[body]]
name = "cart"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
cart_tx = { stiffness = "k", damping = "c" }
"""
NOISE = 0.005


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("diagnose")
    (d / "osc.toml").write_text(BASE)
    return d


def measure(build_model, workdir, name, extra="", params=None):
    """Free decay from 5 cm of a 'true' system, 0.5 % noise, fixed seed."""
    text = BASE.replace('damping = "c" }', f'damping = "c"{extra} }}').replace(
        'name = "osc"', f'name = "truth_{name}"')
    model = build_model(text, f"truth_{name}")
    t = np.arange(0, 3, 1 / 200)
    res = kanegen.simulate(model, (0, t[-1]), x0={"cart_tx": 0.05}, t_eval=t, params=params)
    rng = np.random.default_rng(1)
    x = res["cart_tx"] + NOISE * np.std(res["cart_tx"]) * rng.normal(size=len(t))
    path = workdir / f"{name}.csv"
    np.savetxt(path, np.column_stack([t, x]), delimiter=",", header="t,cart_tx", comments="")
    return path


def test_hidden_coulomb_friction(build_model, workdir):
    data = measure(build_model, workdir, "friction", ", friction = 3.0, friction_velocity = 0.05")
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache")
    best = d.candidates[0]
    assert best.effect == "coulomb_friction" and d.verdict.startswith("missing effect")
    assert best.parameters["Fc_cart_tx"] == pytest.approx(3.0, rel=0.05)
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    assert "linear" in best.evidence
    # --apply writes a new file (never the user's), and compare on it shows the error falling
    out = apply_candidate(d, workdir / "osc_friction.toml")
    with pytest.raises(InputError, match="refusing to overwrite"):
        apply_candidate(d, workdir / "osc.toml")
    with pytest.raises(InputError, match="exists"):
        apply_candidate(d, out)
    from kanegen.validation import compare
    fixed = kanegen.load(out)
    assert compare(fixed, data).error < 2 * NOISE
    assert (workdir / "osc.toml").read_text() == BASE


def test_hidden_cubic_stiffness(build_model, workdir):
    data = measure(build_model, workdir, "cubic", ", cubic_stiffness = 1.0e5")
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", pairs=False)
    best = d.candidates[0]
    assert best.effect == "cubic_stiffness"
    assert best.parameters["k3_cart_tx"] == pytest.approx(1.0e5, rel=0.15)
    assert best.error < d.baseline["error"] / 3
    assert "frequency depends on amplitude" in best.evidence


def test_model_with_noise_is_adequate(build_model, workdir):
    data = measure(build_model, workdir, "none")
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", pairs=False)
    assert d.adequate and d.verdict.startswith("adequate")


def test_wrong_parameter_is_a_refit(build_model, workdir):
    data = measure(build_model, workdir, "wrongk", params={"k": 900.0})
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", pairs=False)
    assert d.verdict.startswith("refit")
    assert d.refit["parameters"]["k"] == pytest.approx(900.0, rel=0.01)


def test_diagnose_cli_json(build_model, workdir, capsys):
    from kanegen.cli import main
    data = measure(build_model, workdir, "friction2", ", friction = 3.0, friction_velocity = 0.05")
    assert main(["diagnose", str(workdir / "osc.toml"), str(data), "--json",
                 "--candidates", "coulomb_friction,viscous_damping", "--no-pairs"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"baseline", "failures", "candidates", "adequate"}
    assert out["candidates"][0]["effect"] == "coulomb_friction"
    assert main(["diagnose", str(workdir / "osc.toml"), str(data), "--candidates", "frict"]) == 1


def test_hidden_viscous_damping(build_model, workdir):
    (workdir / "osc_undamped.toml").write_text(BASE.replace(', damping = "c"', ""))
    data = measure(build_model, workdir, "damping", params={"c": 12.0})
    d = diagnose(workdir / "osc_undamped.toml", data, cache_dir=workdir / "cache", pairs=False)
    best = d.candidates[0]
    assert best.effect == "viscous_damping"
    assert best.parameters["c_cart_tx"] == pytest.approx(12.0, rel=0.05)
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
