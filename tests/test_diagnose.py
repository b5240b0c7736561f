"""diagnose on data with a hidden effect: the effect ranks first, its parameter is recovered,
the error falls to the noise level; negative controls (adequate, refit); --apply."""
import json

import numpy as np
import pytest
from conftest import OSCILLATOR

import kanegen
from kanegen.errors import InputError
from kanegen.measure import synthetic_measurement
from kanegen.measure.diagnose import apply_candidate, diagnose
from kanegen.models import turntable

NOISE = 0.005


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("diagnose")
    (d / "osc.toml").write_text(OSCILLATOR)   # the user's model: 2 kg, 800 N/m, 2 N s/m
    return d


# the 'true' oscillator of every 1-DOF case is the shared rig (conftest's ``oscillator``): its
# hidden joint laws (Coulomb friction Fc, cubic spring k3) are parameters, zero by default, so
# one compiled model serves every case


def consistent(cand, kind=None):
    """The candidate's evidence never contradicts it unsaid: every item that speaks against
    the effect is rendered as "against: ..." in the sentence; with ``kind``, the supporting
    item of that feature (returned)."""
    for it in cand.items:
        assert set(it) == {"kind", "value", "expected_with_effect", "expected_without",
                           "supports", "text"}
        if it["supports"] is False:
            assert "against: " + it["text"] in cand.evidence
        else:
            assert it["text"] in cand.evidence and "against: " + it["text"] not in cand.evidence
    if kind is None:
        return None
    found = [it for it in cand.items if it["kind"] == kind]
    assert found and found[0]["supports"] is True, (kind, cand.items)
    return found[0]


def measure(oscillator, workdir, name, params=None):
    """Free decay from 5 cm of the 'true' system with ``params``, 0.5 % noise, fixed seed."""
    path = workdir / f"{name}.csv"
    synthetic_measurement(oscillator, np.arange(0, 3, 1 / 200), ["cart_tx"], x0={"cart_tx": 0.05},
                          params=params, noise=NOISE, seed=1, path=path)
    return path


@pytest.fixture(scope="module")
def friction(oscillator, workdir):
    """The friction record and its diagnosis, shared by the tests that read them."""
    data = measure(oscillator, workdir, "friction", params={"Fc": 3.0})
    return data, diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache")


def test_hidden_coulomb_friction(workdir, friction):
    data, d = friction
    best = d.candidates[0]
    assert best.effect == "coulomb_friction" and d.verdict.startswith("missing effect")
    assert best.parameters["Fc_cart_tx"] == pytest.approx(3.0, rel=0.05)
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    assert consistent(best, "decay_envelope")["value"] == "linear"
    # --apply writes a new file (never the user's), and compare on it shows the error falling
    out = apply_candidate(d, workdir / "osc_friction.toml")
    with pytest.raises(InputError, match="refusing to overwrite"):
        apply_candidate(d, workdir / "osc.toml")
    with pytest.raises(InputError, match="exists"):
        apply_candidate(d, out)
    from kanegen.measure import compare
    fixed = kanegen.load(out)
    assert compare(fixed, data).error < 2 * NOISE
    assert (workdir / "osc.toml").read_text() == OSCILLATOR


def test_hidden_cubic_stiffness(oscillator, workdir):
    data = measure(oscillator, workdir, "cubic", params={"k3": 1.0e5})
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", pairs=False)
    best = d.candidates[0]
    assert best.effect == "cubic_stiffness"
    assert best.parameters["k3_cart_tx"] == pytest.approx(1.0e5, rel=0.15)
    assert best.error < d.baseline["error"] / 3
    assert consistent(best, "period_drift")["value"] > 0.01   # hardening: slower as it decays


def test_model_with_noise_is_adequate(oscillator, workdir):
    data = measure(oscillator, workdir, "none")
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", pairs=False)
    assert d.adequate and d.verdict.startswith("adequate")


def assert_refit_first(d):
    """A refit verdict: the JSON's first candidate is the refit, no physical effect ranked,
    every fitted candidate in not_supported with its reason."""
    out = json.loads(d.to_json())
    assert d.verdict.startswith("refit") and out["verdict_kind"] == "refit"
    assert out["candidates"][0]["effect"] == "refit"
    assert out["candidates"][0]["parameters"] == d.refit["parameters"]
    assert d.candidates == [] and len(out["candidates"]) == 1
    assert out["not_supported"] and all(c["reason"] for c in out["not_supported"])
    return out


def test_wrong_parameter_is_a_refit(oscillator, workdir):
    """Only the stiffness is wrong (900 N/m, the model says 800): the refit is the answer,
    and every effect fitted on top of it gains nothing significant."""
    data = measure(oscillator, workdir, "wrongk", params={"k": 900.0})
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", pairs=False)
    assert d.refit["parameters"]["k"] == pytest.approx(900.0, rel=0.01)
    # a free decay of one DOF tells k/m, not k and m: the mass is left out of the refit
    assert "m" not in d.refit["parameters"]
    assert any("m left out: its effect on the channels is that of k" in n for n in d.notes)
    out = assert_refit_first(d)
    for c in out["not_supported"]:
        assert c["likelihood_ratio"] < 30 or "about zero" in c["reason"], c


def test_wrong_mass_in_frequency_data_is_a_refit(oscillator, workdir):
    """The cart is 2.3 kg, the model says 2: its measured receptance (force -> displacement,
    1 % noise) shows the mass itself (the mass line above resonance), so the default refit
    takes it in and recovers it -- a refit, not an effect."""
    f = np.linspace(1.0, 12.0, 300)
    data = synthetic_measurement(oscillator, f, ["cart_tx/drive"], params={"m": 2.3},
                                 noise=0.01, seed=6, frf=True, path=workdir / "wrongm_frf.csv")
    (workdir / "osc_driven.toml").write_text(
        OSCILLATOR.replace('name = "osc"', 'name = "osc_driven"') + '[[load]]\nname = "drive"\n'
        'body = "cart"\ndirection = "x"\nlaw = { type = "constant", value = 0.0 }\n')
    d = diagnose(workdir / "osc_driven.toml", workdir / "wrongm_frf.csv",
                 cache_dir=workdir / "cache", pairs=False)
    assert data.kind == "frequency"
    assert_refit_first(d)
    assert d.refit["parameters"]["m"] == pytest.approx(2.3, rel=0.01)
    assert d.refit["parameters"]["k"] == pytest.approx(800.0, rel=0.01)


def test_diagnose_cli_json(oscillator, workdir, capsys):
    from kanegen.cli import main
    data = measure(oscillator, workdir, "friction2", params={"Fc": 3.0})
    assert main(["diagnose", str(workdir / "osc.toml"), str(data), "--candidates", "frict"]) == 1
    assert main(["diagnose", str(workdir / "osc.toml"), str(data), "--report",
                 str(workdir / "r")]) == 1
    assert "--report DIR needs --apply" in capsys.readouterr().err
    fixed = workdir / "osc_cli_fixed.toml"
    assert main(["diagnose", str(workdir / "osc.toml"), str(data), "--json", "--candidates",
                 "coulomb_friction,viscous_damping", "--no-pairs", "--apply", "--out",
                 str(fixed), "--report", str(workdir / "cli_report")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"baseline", "failures", "candidates", "adequate"}
    assert out["candidates"][0]["effect"] == "coulomb_friction"
    assert out["applied"] == str(fixed) and fixed.is_file()
    assert (workdir / "cli_report" / "report.md").read_text().count("coulomb_friction") >= 2


def test_hidden_viscous_damping(oscillator, workdir):
    (workdir / "osc_undamped.toml").write_text(OSCILLATOR.replace(', damping = "c"', ""))
    data = measure(oscillator, workdir, "damping", params={"c": 12.0})
    d = diagnose(workdir / "osc_undamped.toml", data, cache_dir=workdir / "cache", pairs=False)
    best = d.candidates[0]
    assert best.effect == "viscous_damping"
    assert best.parameters["c_cart_tx"] == pytest.approx(12.0, rel=0.05)
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    assert consistent(best, "decay_ratio")["value"] < best.quantities["decay_model"]


def test_two_hidden_effects_found_one_after_the_other(oscillator, workdir):
    """Damping and a cubic spring hidden at once, each of which helps alone: the first
    diagnose finds one (not yet at the noise level), --apply writes it, and a second diagnose
    of the written model finds the other; both values end near the truth."""
    (workdir / "osc_bare.toml").write_text(OSCILLATOR.replace(', damping = "c"', "").replace(
        'name = "osc"', 'name = "osc_bare"'))
    data = measure(oscillator, workdir, "two", params={"k3": 1.0e5, "c": 12.0})
    first = diagnose(workdir / "osc_bare.toml", data, cache_dir=workdir / "cache", pairs=False)
    one = first.best
    assert one.effect in ("viscous_damping", "cubic_stiffness")
    assert 2 * NOISE < one.error < first.baseline["error"] / 3   # helps, does not close
    step = apply_candidate(first, workdir / "osc_step1.toml")
    second = diagnose(step, data, cache_dir=workdir / "cache", pairs=False)
    other = second.best
    assert {one.effect, other.effect} == {"viscous_damping", "cubic_stiffness"}
    assert other.error < 2 * NOISE and other.error < second.baseline["error"] / 3
    values = {**one.parameters, **other.refitted, **other.parameters}
    assert values["c_cart_tx"] == pytest.approx(12.0, rel=0.05)
    assert values["k3_cart_tx"] == pytest.approx(1.0e5, rel=0.15)


# ---------------------------------------------------------------------------------------------
# rotating frame: a point mass on springs on a turntable spun up to W (see test_rotating_frame:
# in the table frame the small-oscillation frequencies are sqrt(k/m) -+ W with both terms,
# sqrt(k/m - W^2) twice with the centrifugal term alone)
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def spin_data(build_model, workdir):
    """6 s from a 5 cm offset while the table spins up to 5 rad/s in 2 s; 0.5 % noise."""
    model = build_model(turntable(5.0, spin_up=2.0, name="truth_turntable"), "truth_turntable")
    path = workdir / "spin.csv"
    synthetic_measurement(model, np.arange(0, 6, 1 / 200), ["slider_tx", "slider_ty"],
                          x0={"slider_tx": 0.05}, noise=NOISE, seed=2, path=path)
    return path


def turntable_without(workdir, effects):
    path = workdir / f"turntable_{'_'.join(effects) or 'plain'}.toml"
    path.write_text(turntable(5.0, spin_up=2.0, effects=["large_motion"] + effects))
    return path


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_hidden_centrifugal_and_coriolis_need_the_pair(workdir, spin_data):
    d = diagnose(turntable_without(workdir, []), spin_data, cache_dir=workdir / "cache")
    best = d.candidates[0]
    assert set(best.effect.split("+")) == {"centrifugal", "coriolis"}
    assert d.tried_pairs and "a pair" in d.verdict and "pairs were tried" in d.verdict
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    singles = {c.effect: c.error for c in d.candidates if "+" not in c.effect}
    assert singles["centrifugal"] > 10 * NOISE and singles["coriolis"] > 10 * NOISE
    assert consistent(best, "mode_split_hz")["value"] > 0
    assert consistent(best, "resonance_gap_percent")["value"] > 0    # they sit high
    assert best.refitted["k"] == pytest.approx(800.0, rel=0.005)


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_hidden_coriolis(workdir, spin_data):
    from kanegen.measure.diagnose import spectral_peaks
    d = diagnose(turntable_without(workdir, ["centrifugal"]), spin_data,
                 cache_dir=workdir / "cache", pairs=False)
    best = d.candidates[0]
    assert best.effect == "coriolis" and d.verdict == "missing effect: coriolis"
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    consistent(best, "mode_split_hz")
    # the split the sentence reports is the closed form's: sqrt(k/m) -+ W at full spin
    data = np.loadtxt(spin_data, delimiter=",", skiprows=1)
    steady = data[:, 0] >= 2.0
    peaks = spectral_peaks(data[steady, 1], data[steady, 0])
    np.testing.assert_allclose(peaks, (np.sqrt(400.0) + np.array([-5.0, 5.0])) / (2 * np.pi),
                               rtol=0.01)
    split = best.quantities["mode_split_hz"]
    assert f"split {split:.3f} Hz" in best.evidence
    assert split == pytest.approx(peaks[1] - peaks[0], abs=0.005)
    assert split == pytest.approx(2 * 5.0 / (2 * np.pi), rel=0.01)


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_hidden_centrifugal(workdir, spin_data):
    d = diagnose(turntable_without(workdir, ["coriolis"]), spin_data,
                 cache_dir=workdir / "cache", pairs=False)
    best = d.candidates[0]
    assert best.effect == "centrifugal" and d.verdict.startswith("missing effect: centrifugal")
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    # the spin rate changes over the record, so no constant spring can stand in for it
    assert d.refit["error"] > 3 * best.error
    assert consistent(best, "resonance_gap_percent")["value"] > 0     # they sit high
    consistent(best, "early_resonance_gap_percent")                  # and grow with the spin


PENDULUM = """
name = "pend"
gravity = [0, 0, "-g"]
effects = ["gravity", "viscous_damping"]
[parameters]
m = { value = 1.0, unit = "kg" }
l = { value = 0.5, unit = "m" }
c = { value = 0.002, unit = "N m s/rad" }
g = 9.81
[[body]]
name = "arm"
parent = "ground"
joint = "revolute"
axis = "y"
mass = "m"
mass_centre = [0, 0, "-l"]
inertia = ["m*l**2/100", "m*l**2/100", "m*l**2/100"]
[body.dof]
arm_ry = { damping = "c" }
"""


def record(model, path, x0, channels, t_end, seed=3):
    synthetic_measurement(model, np.arange(0, t_end, 1 / 200), channels, x0=x0, noise=NOISE,
                          seed=seed, path=path)
    return path


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_hidden_large_motion(build_model, workdir):
    """A pendulum swinging from 1.2 rad (lightly damped: 3 % amplitude loss over the record),
    given as a linear model (effects without large_motion): the period of the real swing is
    9.8 % longer (elliptic integral)."""
    truth = build_model(PENDULUM.replace('effects = ["gravity", "viscous_damping"]\n', "")
                        .replace('name = "pend"', 'name = "truth_pend"'), "truth_pend")
    data = record(truth, workdir / "swing.csv", {"arm_ry": 1.2}, ["arm_ry"], 8.0)
    (workdir / "pend.toml").write_text(PENDULUM)
    d = diagnose(workdir / "pend.toml", data, cache_dir=workdir / "cache")
    best = d.candidates[0]
    assert best.effect == "large_motion" and d.verdict == "missing effect: large_motion"
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    # the period ratio in the sentence against the exact pendulum period, 2K(sin(a/2))/pi
    from scipy.special import ellipk
    exact = 2 * ellipk(np.sin(0.6) ** 2) / np.pi
    assert consistent(best, "period_ratio")["value"] > 1.005          # it lengthens
    ratio = best.quantities["period_ratio"]
    assert f"the measured period is {ratio:.3f} x the model's" in best.evidence
    assert ratio == pytest.approx(exact, rel=0.02)


def test_friction_beside_a_wrong_length(build_model, workdir):
    """A pendulum whose pivot has Coulomb friction (0.02 N m) and whose mass centre sits at
    0.55 m where the model says 0.5, released from 0.3 rad: friction ranks first, with the
    length refitted beside it (the default refit takes the geometry the data identify)."""
    truth = build_model(PENDULUM.replace('name = "pend"', 'name = "truth_pend_fr"')
                        .replace("l = { value = 0.5,", "l = { value = 0.55,")
                        .replace('"viscous_damping"]', '"viscous_damping", "coulomb_friction"]')
                        .replace('arm_ry = { damping = "c" }',
                                 'arm_ry = { damping = "c", friction = 0.02, '
                                 'friction_velocity = 0.01 }'), "truth_pend_fr")
    data = record(truth, workdir / "swing_fr.csv", {"arm_ry": 0.3}, ["arm_ry"], 6.0)
    (workdir / "pend_l.toml").write_text(PENDULUM.replace('name = "pend"', 'name = "pend_l"'))
    d = diagnose(workdir / "pend_l.toml", data, cache_dir=workdir / "cache", pairs=False)
    best = d.best
    assert best.effect == "coulomb_friction" and d.verdict == "missing effect: coulomb_friction"
    assert best.parameters["Fc_arm_ry"] == pytest.approx(0.02, rel=0.1)
    assert best.refitted["l"] == pytest.approx(0.55, rel=0.01)
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    consistent(best)    # a 20 % decay: too short to tell the envelope's shape, and said so


DOUBLE = """
name = "dps"
[parameters]
m1 = { value = 1.0, unit = "kg" }
m2 = { value = 0.8, unit = "kg" }
l1 = { value = 0.6, unit = "m" }
l2 = { value = 0.5, unit = "m" }
k1 = { value = 30.0, unit = "N m/rad" }
k2 = { value = 15.0, unit = "N m/rad" }
c1 = { value = 0.05, unit = "N m s/rad" }
c2 = { value = 0.03, unit = "N m s/rad" }
[[body]]
name = "upper"
parent = "ground"
joint = "revolute"
axis = "y"
mass = "m1"
mass_centre = [0, 0, "-l1/2"]
inertia = ["m1*l1**2/12", "m1*l1**2/12", 0]
[body.dof]
upper_ry = { stiffness = "k1", damping = "c1" }
[[body]]
name = "lower"
parent = "upper"
joint = "revolute"
axis = "y"
location = [0, 0, "-l1"]
mass = "m2"
mass_centre = [0, 0, "-l2/2"]
inertia = ["m2*l2**2/12", "m2*l2**2/12", 0]
[body.dof]
lower_ry = { stiffness = "k2", damping = "c2" }
"""


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_hidden_gravity(build_model, workdir):
    """A sprung double pendulum measured hanging in gravity, modelled without it: refitting
    the springs, masses and lengths the data identify cannot make up gravity's coupling
    stiffness."""
    truth = build_model(DOUBLE.replace('name = "dps"', 'name = "truth_dps"\ngravity = [0, 0, '
                                       '-9.81]'), "truth_dps")
    data = record(truth, workdir / "dps.csv", {"upper_ry": 0.3, "lower_ry": -0.2},
                  ["upper_ry", "lower_ry"], 4.0)
    (workdir / "dps.toml").write_text(DOUBLE)
    d = diagnose(workdir / "dps.toml", data, cache_dir=workdir / "cache")
    best = d.candidates[0]
    assert best.effect == "gravity" and d.verdict == "missing effect: gravity"
    assert best.parameters["g_fit"] == pytest.approx(9.81, rel=0.01)
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    assert d.refit["error"] > 3 * best.error and best.likelihood_ratio > 1e3
    consistent(best)


def test_add_effect_cli_writes_a_new_file_and_builds_it(workdir, capsys):
    """add-effect: the new damper at the given value, the same physics as writing it by hand
    (a 2 kg mass on 800 N/m with c = 2 + 12 N s/m: damping ratio 14 / (2 sqrt(k m)))."""
    from kanegen.cli import main
    src = workdir / "osc_for_add.toml"
    src.write_text(OSCILLATOR.replace('name = "osc"', 'name = "osc_add"').replace(
        ', damping = "c"', ""))
    out = workdir / "osc_damped.toml"
    assert main(["add-effect", str(src), "viscous_damping", "--param", "c_cart_tx=14",
                 "-o", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["new_parameters"] == ["c_cart_tx"] and rep["left_at_zero"] == [] and rep["built"]
    model = kanegen.load(out)
    from kanegen.analysis import modes
    zeta = modes(model.linearize()).damping_ratios[0]
    assert zeta == pytest.approx(14.0 / (2 * np.sqrt(800.0 * 2.0)), rel=1e-9)
    # never overwrites an existing file, least of all the source, unless --force
    assert main(["add-effect", str(src), "viscous_damping", "-o", str(out)]) == 1
    assert "exists" in capsys.readouterr().err
    assert main(["add-effect", str(src), "viscous_damping", "-o", str(src)]) == 1
    assert "refusing to overwrite the model file itself" in capsys.readouterr().err
    assert main(["add-effect", str(src), "viscous_damping", "--param", "c_cart_tx=3", "-o",
                 str(out), "--force", "--no-build"]) == 0
    assert 'value = 3.0' in out.read_text()
    capsys.readouterr()
    assert main(["add-effect", str(src), "viscous_damping", "--param", "c_cart=1",
                 "-o", str(workdir / "x.toml")]) == 1
    err = capsys.readouterr().err
    assert "c_cart" in err and "c_cart_tx" in err and not (workdir / "x.toml").exists()
    assert main(["add-effect", str(src), "centrifugal", "-o", str(workdir / "y.toml")]) == 1
    assert "prescribed rotation" in capsys.readouterr().err
    assert "damping" not in src.read_text()


def test_report_and_python_api(workdir, friction):
    data, d = friction
    cmp = kanegen.compare(workdir / "osc.toml", data)
    assert cmp.error == pytest.approx(0.70, abs=0.05)
    assert d.best.effect == "coulomb_friction"
    fig = d.plot()
    assert len(fig.axes) == 2
    from kanegen.measure.diagnose import apply_candidate, write_report
    fixed = apply_candidate(d, workdir / "osc_friction_report.toml")
    report = write_report(d, workdir / "report", fixed_model_file=fixed)
    text = report.read_text()
    table = json.loads((workdir / "report" / "report.json").read_text())
    assert table["effect"] == "coulomb_friction" and table["after_source"] == fixed.name
    before = table["channels"]["cart_tx"]["before"]
    assert before == d.baseline["per_channel"]["cart_tx"]["error"]
    # the 'after' column is compare on the written file: it reproduces the fitted error
    after = table["channels"]["cart_tx"]["after"]
    assert "coulomb_friction" in text and f"| cart_tx | {before:.4f} | {after:.4f} |" in text
    assert after == pytest.approx(kanegen.compare(fixed, data).error, rel=1e-9)
    assert after == pytest.approx(d.best.error, abs=0.002) and after < 2 * NOISE
    for png in ("overlay.png", "errors.png"):
        assert (workdir / "report" / png).stat().st_size > 10000
    with pytest.raises(InputError, match="model file"):
        kanegen.diagnose(kanegen.load(workdir / "osc.toml"), data)


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_frequency_domain_hidden_coriolis(build_model, workdir):
    """A measured FRF of the turntable (constant 3 rad/s, dampers, a force on the slider): the
    model without Coriolis terms has one resonance sqrt(k/m - W^2) where the data have two,
    sqrt(k/m) -+ W (closed form, rotating frame)."""
    text = turntable(3.0, damping=4.0) + \
        '[[load]]\nname = "push"\nbody = "slider"\ndirection = "x"\nlaw = { type = "constant", ' \
        'value = 0.0 }\n'
    truth = build_model(text.replace('name = "turntable"', 'name = "truth_frf"'), "truth_frf")
    f = np.linspace(1.0, 6.0, 400)
    data = workdir / "frf.csv"
    record = synthetic_measurement(truth, f, ["slider_tx/push"], noise=NOISE, seed=4, path=data,
                                   frf=True)
    model = workdir / "turntable_frf.toml"
    model.write_text(text.replace('name = "turntable"', 'name = "turntable_frf"\neffects = '
                                  '["large_motion", "centrifugal", "viscous_damping"]'))
    d = diagnose(model, data, cache_dir=workdir / "cache")
    best = d.candidates[0]
    assert best.effect == "coriolis" and d.verdict.startswith("missing effect: coriolis")
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    assert any("not identifiable from frequency-domain data" in n for n in d.notes)
    consistent(best, "mode_split_hz")
    from kanegen.measure.diagnose import frf_peaks
    np.testing.assert_allclose(frf_peaks(record.channels["slider_tx/push"], f),
                               (20.0 + np.array([-3.0, 3.0])) / (2 * np.pi), rtol=0.01)


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_rotating_rod_frf_with_the_centrifugal_term_hidden(workdir):
    """Seed 001's elastic rod turning at 150 rad/s (three assumed modes a field), its measured
    tip-force FRF near the first resonances; the model file leaves the centrifugal terms out."""
    from kanegen.model import to_toml
    from kanegen.models.rods import rod_chain
    (workdir / "rod_truth.toml").write_text(to_toml(rod_chain(1, modes=3,
                                                              name="rod_truth").to_dict()))
    user = rod_chain(1, modes=3, name="rod_user",
                     effects=("large_motion", "coriolis", "viscous_damping"))
    (workdir / "rod_user.toml").write_text(to_toml(user.to_dict()))
    truth = kanegen.load(workdir / "rod_truth.toml")
    data = workdir / "rod_frf.csv"
    synthetic_measurement(truth, np.linspace(300.0, 500.0, 400), ["rod1_u1/F"], noise=NOISE,
                          seed=5, path=data, frf=True)
    d = diagnose(workdir / "rod_user.toml", data, cache_dir=workdir / "cache")
    best = d.candidates[0]
    assert best.effect == "centrifugal" and d.verdict.startswith("missing effect: centrifugal")
    # at one spin rate a stiffer, shorter rod (the refit moves the rod's own properties) fits
    # the band as well: the verdict says so, and keeps the effect with the model's own values
    assert "the data cannot tell them apart" in d.verdict and best.shift <= 0.01
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    assert d.noise_level == pytest.approx(NOISE, rel=0.4)   # robust to the sharp resonances
    assert "150.00 rad/s" in consistent(best, "resonance_gap_percent")["text"]


# ---------------------------------------------------------------------------------------------
# seed 002: the seated human's trunk (five segments on vertical joint springs and dampers) on a
# vibrating seat, four accelerometers (pelvis, lumbar, chest, head), the seat's acceleration
# measured and driving the model; the lumbar spring is stiffer at large deflection (cubic)
# ---------------------------------------------------------------------------------------------
K3_LUMBAR = 2.0e9   # N/m^3: at the 3 mm peak deflection the cubic adds ~20 % to k_lumbar_z


@pytest.mark.slow   # a diagnosis study of 20-120 s
def test_seated_human_hidden_nonlinear_spine_spring(build_model, workdir):
    from kanegen.measure import compare, synthetic_measurement
    from kanegen.models.human import ACCELEROMETERS, seat_sweep, stiff_lumbar, trunk_accelerometers
    trunk = trunk_accelerometers()
    (workdir / "trunk.toml").write_text(trunk)
    truth_text = trunk.replace('name = "human13_trunk_chain"', 'name = "truth_spine"')
    truth = build_model(stiff_lumbar(truth_text, K3_LUMBAR), "truth_spine")
    t = np.arange(0, 4, 1 / 200)
    data = workdir / "spine.csv"
    synthetic_measurement(truth, t, list(ACCELEROMETERS), {"ground_acceleration": seat_sweep(t)},
                          noise=NOISE, seed=5, path=data)   # from sitting still
    # the spine springs are the suspects: refitted with every candidate
    d = diagnose(workdir / "trunk.toml", data, cache_dir=workdir / "cache", pairs=False,
                 uncertain=["k_lumbar_z", "k_thoracic_z"])
    best = d.best
    assert best.effect == "cubic_stiffness" and d.verdict == "missing effect: cubic_stiffness"
    assert best.items[0]["kind"] == "location"
    assert best.items[0]["value"] == ["center_torso_tz"]   # the lumbar joint
    assert best.parameters["k3_center_torso_tz"] == pytest.approx(K3_LUMBAR, rel=0.1)
    assert best.error < 2 * NOISE and best.error < d.baseline["error"] / 3
    assert d.refit["error"] > 2 * best.error    # a stiffer linear spring is not enough
    assert consistent(best, "residual_exponent")["value"] > 1.3
    # --apply puts the spring where it was found, and compare on the file confirms the fit
    out = apply_candidate(d, workdir / "trunk_spine.toml")
    text = out.read_text()
    assert "k3_center_torso_tz" in text and "k3_head_tz" not in text
    assert compare(kanegen.load(out), data).error < 2 * NOISE
