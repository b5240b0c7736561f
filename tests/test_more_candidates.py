"""The rarer joint laws as diagnose candidates -- quadratic drag, backlash, a spring stiffer on
one side -- found where they act, with 0.5 % noise and fixed seeds. They are tried, with the
sensor faults, when none of the common candidates closes the gap."""
import numpy as np
import pytest
from conftest import OSCILLATOR, SWING

import kanegen
from kanegen.measure import synthetic_measurement
from kanegen.measure.diagnose import diagnose

NOISE = 0.005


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


MOUNTED = '''name = "mounted"
effects = ["large_motion", "viscous_damping"]
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 800.0, unit = "N/m" }
c = { value = 2.0, unit = "N s/m" }
[[body]]
name = "mount"
parent = "ground"
joint = "fixed"
mass = 5.0
[[body]]
name = "cart"
parent = "mount"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
cart_tx = { stiffness = "k", damping = "c" }
[[output]]
name = "cart_acc"
body = "cart"
quantity = "acceleration"
axis = "x"
'''


def test_a_compliant_mount_is_released_and_written(workdir, monkeypatch):
    """The data come from a model with one more DOF: the cart's mount (5 kg), drawn as fixed,
    gives along x (20 kN/m, 20 N s/m). Marked as possibly compliant along x and z, the release
    along x is found (z moves no channel), its spring and damper within 1 % and 3 %, the
    residual's line of the mode the model lacks said as evidence; --apply's model file has the
    released DOF and reproduces the record at the noise level."""
    from kanegen.measure import compare
    from kanegen.measure.diagnose import apply_candidate
    monkeypatch.chdir(workdir)
    truth = MOUNTED.replace('name = "mounted"', 'name = "mounted_truth"').replace(
        'joint = "fixed"\nmass = 5.0', 'joint = "prismatic"\naxis = "x"\nmass = 5.0\n'
        '[body.dof]\nmount_tx = { stiffness = 20000.0, damping = 20.0 }')
    (workdir / "mounted.toml").write_text(MOUNTED)
    (workdir / "mounted_truth.toml").write_text(truth)
    data = synthetic_measurement(kanegen.load(workdir / "mounted_truth.toml"),
                                 np.arange(0, 3, 1 / 400), ["cart_tx", "cart_acc"],
                                 x0={"cart_tx": 0.03}, noise=NOISE, seed=3)
    d = diagnose(workdir / "mounted.toml", data, cache_dir=workdir / "cache",
                 compliant=["mount.tx", "mount.tz"])
    assert d.verdict == "missing effect: compliant_joint"
    best = d.best
    assert best.released == "mount.tx"
    assert abs(best.parameters["kc_mount_tx"] / 20000 - 1) < 0.01
    assert abs(best.parameters["cc_mount_tx"] / 20 - 1) < 0.03
    assert next(i for i in best.items if i["kind"] == "residual_lines_hz")["supports"]
    written = apply_candidate(d, workdir / "released.toml")
    fixed = kanegen.load(written)
    assert "mount_tx" in fixed.coordinates
    assert compare(fixed, data).error < 1.5 * NOISE + 1e-3


@pytest.mark.parametrize("release, message", [
    ("mast.tx", "no body 'mast'"), ("mount.qx", "the primitive must be one of"),
    ("cart.tx", "already moves along tx")])
def test_a_release_the_model_cannot_have_is_refused(workdir, release, message):
    """--compliant names a body of the model and a direction its joint does not move in."""
    from kanegen.errors import InputError
    (workdir / "mounted.toml").write_text(MOUNTED)
    data = synthetic_measurement(kanegen.load("pendulum"), np.arange(0, 1, 0.01), ["bob_ry"])
    with pytest.raises(InputError, match=message):
        diagnose(workdir / "mounted.toml", data, cache_dir=workdir / "cache",
                 compliant=[release])
