"""The rarer joint laws as diagnose candidates -- quadratic drag, backlash, a spring stiffer on
one side -- found where they act, with 0.5 % noise and fixed seeds. They are tried, with the
sensor faults, when none of the common candidates closes the gap."""
import numpy as np
import pytest
from conftest import OSCILLATOR

import kanegen
from kanegen.measure import synthetic_measurement
from kanegen.measure.diagnose import diagnose

NOISE = 0.005

SWING = '''name = "swing"
gravity = [0, 0, "-g"]
effects = ["large_motion", "gravity", "viscous_damping"]
[parameters]
m = { value = 1.0, unit = "kg" }
l = { value = 0.8, unit = "m" }
g = { value = 9.81, unit = "m/s^2" }
c = { value = 0.01, unit = "N m s/rad" }
[[body]]
name = "bob"
parent = "ground"
joint = "revolute"
axis = "y"
mass = "m"
mass_centre = [0, 0, "-l"]
inertia = [0.001, 0.001, 0.001]
[body.dof]
bob_ry = { damping = "c" }
'''

# two carts in series on springs (the second rides on the first), both positions measured
TWO = '''name = "two"
effects = ["large_motion", "viscous_damping"]
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 800.0, unit = "N/m" }
c = { value = 1.0, unit = "N s/m" }
[[body]]
name = "c1"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
c1_tx = { stiffness = "k", damping = "c" }
[[body]]
name = "c2"
parent = "c1"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
c2_tx = { stiffness = "k", damping = "c" }
'''


def truth(text, name, effect, law, dof):
    """The model with a hidden law at ``dof`` (its effect switched on)."""
    out = text.replace('name = "', f'name = "{name}_', 1).replace(
        '"viscous_damping"]', f'"viscous_damping", "{effect}"]')
    return out.replace(f"{dof} = {{ ", f"{dof} = {{ {law}, ")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("more_candidates")


def found(workdir, model_text, truth_text, channels, x0, seconds=3.0, rate=200):
    (workdir / "model.toml").write_text(model_text)
    (workdir / "truth.toml").write_text(truth_text)
    m = kanegen.load(workdir / "truth.toml")
    data = synthetic_measurement(m, np.arange(0, seconds, 1 / rate), channels, x0=x0,
                                 noise=NOISE, seed=5)
    return diagnose(workdir / "model.toml", data, cache_dir=workdir / "cache")


def test_quadratic_drag_on_a_pendulum(workdir):
    """A pendulum released at 1 rad loses its swing to drag -c2 |u| u (c2 = 0.05 N m s^2/rad^2)
    the model's small viscous damper cannot give: found after the common candidates fall short,
    c2 within 1 %."""
    d = found(workdir, SWING, truth(SWING, "drag", "quadratic_damping",
                                    "quadratic_damping = 0.05", "bob_ry").replace(
        'name = "drag_swing"', 'name = "swing_drag"'), ["bob_ry"], {"bob_ry": 1.0},
              seconds=10.0, rate=100)
    assert d.verdict == "missing effect: quadratic_damping"
    assert abs(d.best.parameters["c2_bob_ry"] / 0.05 - 1) < 0.01
    assert any("quadratic_damping" in n and "were tried as well" in n for n in d.notes)


def test_a_gap_in_the_second_spring_is_found_there(workdir):
    """Backlash of 4 mm in the second cart's spring: located at c2_tx, not c1_tx, the gap
    within 2 %; the period lengthening as the motion decays speaks for it."""
    d = found(workdir, TWO, truth(TWO, "gap", "backlash", "gap = 0.004", "c2_tx"),
              ["c1_tx", "c2_tx"], {"c1_tx": 0.02, "c2_tx": 0.03})
    assert d.verdict == "missing effect: backlash"
    assert list(d.best.parameters) == ["gap_c2_tx"]
    assert abs(d.best.parameters["gap_c2_tx"] / 0.004 - 1) < 0.02


def test_a_spring_stiffer_on_one_side(workdir):
    """The cart's spring is 400 N/m stiffer below rest: found (dk within 1 %), the lopsided
    swing said as evidence."""
    d = found(workdir, OSCILLATOR, truth(OSCILLATOR.replace(
        'name = "osc"', 'name = "osc"\neffects = ["large_motion", "viscous_damping"]'),
        "bil", "bilinear_stiffness", "bilinear_stiffness = 400.0", "cart_tx"),
        ["cart_tx"], {"cart_tx": 0.03})
    assert d.verdict == "missing effect: bilinear_stiffness"
    assert abs(d.best.parameters["dk_cart_tx"] / 400.0 - 1) < 0.01
    lop = next(i for i in d.best.items if i["kind"] == "asymmetry")
    assert lop["supports"]
