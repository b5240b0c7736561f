"""Discovery when no candidate explains the data: the form of the missing generalized force
from a library of terms in a coordinate's deflection and rate, chosen sparsely and
cross-validated, then fitted to the record and written into a model file."""
import json

import numpy as np
import pytest
from conftest import OSCILLATOR

import kanegen
from kanegen.cli import main
from kanegen.measure import compare, synthetic_measurement
from kanegen.measure.diagnose import diagnose

NOISE = 0.005

# three carts in series on springs and dampers, every position measured
CHAIN3 = '''name = "carts3"
effects = ["large_motion", "viscous_damping"]
[parameters]
m = { value = 1.5, unit = "kg" }
k = { value = 900.0, unit = "N/m" }
c = { value = 1.0, unit = "N s/m" }
''' + "".join(f'''[[body]]
name = "c{i}"
parent = "{'ground' if i == 1 else f'c{i - 1}'}"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
c{i}_tx = {{ stiffness = "k", damping = "c" }}
''' for i in (1, 2, 3))


def hidden(text, name, coordinate, expression):
    """The model with a generalized force it does not know of."""
    return text.replace('name = "', f'name = "{name}_', 1) + f'''
[[generalized_force]]
name = "hidden"
coordinate = "{coordinate}"
expression = "{expression}"
'''


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("discovery")


def test_a_force_outside_the_catalogue_is_discovered_and_written(workdir, monkeypatch,
                                                                   capsys):
    """The cart's damping grows with its deflection squared (-3e4 x^2 u, N): no candidate or
    pair closes the gap (all of them: tests/test_uncertainty.py's force of time alone; here
    the two that come closest), so the verdict is unexplained -- and discovery names the term, its
    sign and size (within 1 %), the error with it at the noise level; --apply writes it as a
    [[generalized_force]] whose model reproduces the record."""
    monkeypatch.chdir(workdir)
    (workdir / "osc.toml").write_text(OSCILLATOR)
    (workdir / "truth.toml").write_text(hidden(OSCILLATOR, "x2u", "cart_tx", "-3.0e4*q**2*u"))
    data = synthetic_measurement(kanegen.load(workdir / "truth.toml"), np.arange(0, 3, 1 / 200),
                                 ["cart_tx"], x0={"cart_tx": 0.05}, noise=NOISE, seed=5,
                                 path=workdir / "decay.csv")
    # two candidates that come close (a damper growing with speed, a stiffening spring)
    main(["diagnose", "osc.toml", "decay.csv", "--candidates",
          "quadratic_damping,cubic_stiffness", "--apply", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["unexplained"] is True
    found = out["discovery"]
    assert found["coordinates"] == ["cart_tx"]
    assert [t["term"] for t in found["terms"]] == ["x2u"]
    assert abs(found["terms"][0]["coefficient"] / -3.0e4 - 1) < 0.01
    assert found["error"] < 1.5 * NOISE + 1e-3
    assert found["terms"][0]["unit"] == "N/(m^2 m/s)"
    written = kanegen.model.read_model(out["applied"])
    assert [f.coordinate for f in written.generalized_forces] == ["cart_tx"]
    assert compare(kanegen.load(out["applied"]), data).error < 1.5 * NOISE + 1e-3


def test_the_library_finds_the_force_at_the_middle_cart(workdir):
    """Three carts, every position measured; the middle joint's damping grows with its
    deflection squared (-2e4 x^2 u). With no candidate tried, discovery locates it at c2_tx
    (not c1 or c3), keeps the one term with its sign (within 2 %)."""
    (workdir / "carts3.toml").write_text(CHAIN3)
    (workdir / "truth3.toml").write_text(hidden(CHAIN3, "mid", "c2_tx", "-2.0e4*q**2*u"))
    data = synthetic_measurement(kanegen.load(workdir / "truth3.toml"),
                                 np.arange(0, 3, 1 / 200), ["c1_tx", "c2_tx", "c3_tx"],
                                 x0={"c1_tx": 0.02, "c2_tx": 0.05, "c3_tx": -0.02},
                                 noise=NOISE, seed=8)
    d = diagnose(workdir / "carts3.toml", data, cache_dir=workdir / "cache", candidates=[])
    assert d.verdict_kind == "unexplained" and d.discovery is not None
    assert d.discovery.coordinates == ["c2_tx"]
    terms = {t["term"]: t["coefficient"] for t in d.discovery.terms}
    assert list(terms) == ["x2u"] and abs(terms["x2u"] / -2.0e4 - 1) < 0.02
    assert d.discovery.error < 1.5 * NOISE + 1e-3
    assert "discovered at c2_tx" in d.summary()
