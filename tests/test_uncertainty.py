"""How sure a diagnosis is: every fitted parameter's standard error and 95 % interval from the
Jacobian at the optimum, and the parameters the channels cannot tell apart."""
import json

import numpy as np
import pytest
from conftest import OSCILLATOR

from kanegen.measure import synthetic_measurement
from kanegen.measure.diagnose import diagnose

NOISE = 0.005


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("uncertainty")
    (d / "osc.toml").write_text(OSCILLATOR)   # the user's model: 2 kg, 800 N/m, 2 N s/m
    return d


def decay(oscillator, seed, params):
    """Free decay from 5 cm of the test rig, 3 s at 200 Hz, 0.5 % noise."""
    return synthetic_measurement(oscillator, np.arange(0, 3, 1 / 200), ["cart_tx"],
                                 x0={"cart_tx": 0.05}, params=params, noise=NOISE, seed=seed)


def test_a_refit_carries_intervals_and_names_what_the_channels_cannot_separate(
        oscillator, workdir):
    """k and c of a 1-DOF free decay are fixed by its frequency and decay: intervals that hold
    the truth, shown in the summary and the JSON. With the mass also refitted, the decay
    fixes k/m and c/m only: the three are named as one combination, their intervals not
    claimed (a parameter the data cannot fix is never given a narrow interval)."""
    data = decay(oscillator, 4, {"k": 900.0, "c": 3.0})
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", candidates=[],
                 uncertain=["k", "c"])
    assert d.candidates == [] and d.not_supported == []        # candidates=[]: none tried
    sure = d.refit["uncertainty"]
    for name, truth in (("k", 900.0), ("c", 3.0)):
        lo, hi = sure["parameters"][name]["interval_95"]
        assert lo < truth < hi and lo < d.refit["parameters"][name] < hi
        # 0.5 % noise on 600 samples: k to about 0.01 %, c to about 0.1 %
        assert 0 < hi - lo < {"k": 1e-3, "c": 1e-2}[name] * truth
    assert sure["correlated"] == [] and sure["unidentifiable"] == []
    assert "k: 900 [" in d.summary()
    first = json.loads(d.to_json())["candidates"][0]
    assert first["effect"] == "refit" and set(first["uncertainty"]["parameters"]) == {"k", "c"}

    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", candidates=[],
                 uncertain=["k", "m", "c"])
    sure = d.refit["uncertainty"]
    assert sure["unidentifiable"] == ["k", "m", "c"]
    assert all(u["standard_error"] == float("inf") for u in sure["parameters"].values())
    assert "only a combination of k, m, c is fixed by these channels" in d.summary()
    assert "m: " in d.summary() and "[not identifiable]" in d.summary()


def test_a_candidate_carries_the_interval_of_its_own_parameter(oscillator, workdir):
    """The hidden cubic spring's fitted k3 with an interval that holds the truth."""
    data = decay(oscillator, 1, {"k3": 1.0e5})
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache",
                 candidates=["cubic_stiffness"], pairs=False)
    best = d.best
    assert best.effect == "cubic_stiffness"
    lo, hi = best.uncertainty.parameters["k3_cart_tx"]["interval_95"]
    assert lo < 1.0e5 < hi and hi - lo < 0.2e5
    assert set(best.uncertainty.parameters) == {"k3_cart_tx", *best.refitted}


@pytest.mark.slow   # 50 diagnoses of a 1-DOF decay: about 15 s
def test_intervals_cover_the_truth_at_their_level(oscillator, workdir):
    """Over 50 noise draws the 95 % intervals of k and c hold the true values 90-99 % of
    the time (100 intervals; the linearised covariance with the residual's own variance)."""
    hits = 0
    for seed in range(50):
        d = diagnose(workdir / "osc.toml", decay(oscillator, seed, {"k": 900.0, "c": 3.0}),
                     cache_dir=workdir / "cache", candidates=[], uncertain=["k", "c"])
        for name, truth in (("k", 900.0), ("c", 3.0)):
            lo, hi = d.refit["uncertainty"]["parameters"][name]["interval_95"]
            hits += lo <= truth <= hi
    assert 90 <= hits <= 99


def coloured_decay(oscillator, seed, phi=0.9):
    """The free decay of :func:`decay` (k 900, c 3) with 0.5 % AR(1) noise of lag-1
    correlation ``phi`` (a sensor's low-pass, or a model error, leaves a smooth residual)."""
    clean = synthetic_measurement(oscillator, np.arange(0, 3, 1 / 200), ["cart_tx"],
                                  x0={"cart_tx": 0.05}, params={"k": 900.0, "c": 3.0})
    rng = np.random.default_rng(seed)
    e = rng.standard_normal(len(clean.x))
    for i in range(1, len(e)):
        e[i] += phi * e[i - 1]
    x = clean.channels["cart_tx"]
    return type(clean)("time", clean.x, {"cart_tx": x + NOISE * np.std(x) * e / np.std(e)},
                       {}, "coloured")


def test_a_residual_that_is_not_white_gets_intervals_from_a_window_bootstrap(
        oscillator, workdir, monkeypatch):
    """Under coloured noise the Jacobian's intervals are too narrow (they take every sample as
    independent); the refit's come from a bootstrap over windows of the record instead --
    several times wider, said in the summary and the JSON -- while a white residual keeps the
    Jacobian's."""
    from kanegen.measure.diagnose import uncertainty
    data = coloured_decay(oscillator, 7)
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", candidates=[],
                 uncertain=["k", "c"], discover=False)
    sure = d.refit["uncertainty"]
    assert sure["method"] == "window bootstrap" and sure["residual_lag1"] > 0.5
    assert "from a bootstrap over windows of the record" in d.summary()
    monkeypatch.setattr(uncertainty, "WHITE_LAG1", 2.0)     # the Jacobian's alone
    narrow = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", candidates=[],
                      uncertain=["k", "c"], discover=False).refit["uncertainty"]
    assert narrow["method"] == "jacobian"
    width = {n: np.diff(u["parameters"]["c"]["interval_95"])[0] for n, u in
             (("boot", sure), ("jac", narrow))}
    assert width["boot"] > 2 * width["jac"]
    white = diagnose(workdir / "osc.toml", decay(oscillator, 4, {"k": 900.0, "c": 3.0}),
                     cache_dir=workdir / "cache", candidates=[], uncertain=["k", "c"])
    assert white.refit["uncertainty"]["method"] == "jacobian"


@pytest.mark.slow   # 50 diagnoses of a 1-DOF decay: about 15 s
def test_bootstrap_intervals_cover_the_truth_under_coloured_noise(oscillator, workdir):
    """Over 50 draws of AR(1) noise (lag-1 correlation 0.9) the window bootstrap's 95 %
    intervals of k and c hold the truth 90-99 % of the time (the Jacobian's: about 35 %)."""
    hits = 0
    for seed in range(50):
        # (no discovery: the coloured noise, smooth, reads as a model error)
        d = diagnose(workdir / "osc.toml", coloured_decay(oscillator, 100 + seed),
                     cache_dir=workdir / "cache", candidates=[], uncertain=["k", "c"],
                     discover=False)
        for name, truth in (("k", 900.0), ("c", 3.0)):
            lo, hi = d.refit["uncertainty"]["parameters"][name]["interval_95"]
            hits += lo <= truth <= hi
    assert 90 <= hits <= 99


def test_a_force_outside_every_candidate_is_unexplained(oscillator, workdir):
    """The cart driven by a 5 N sweep the model knows nothing of (a force of time alone, no
    measured input): no catalogue effect closes the gap, so none is claimed -- the verdict is
    unexplained, with the fits that came closest, in the text and the JSON."""
    data = synthetic_measurement(oscillator, np.arange(0, 3, 1 / 200), ["cart_tx"],
                                 x0={"cart_tx": 0.01}, params={"A": 5.0}, noise=NOISE, seed=2)
    d = diagnose(workdir / "osc.toml", data, cache_dir=workdir / "cache", pairs=False)
    assert d.verdict_kind == "unexplained" and d.verdict.startswith("unexplained")
    assert "missing effect" not in d.verdict
    out = json.loads(d.to_json())
    assert out["unexplained"] is True and out["closest"]
    assert all(c["error"] > d.floor for c in out["closest"])
    assert out["closest"] == sorted(out["closest"], key=lambda c: c["error"])
    assert "closest fits: " in d.summary()


TWO_CARTS = """
name = "two_carts"
[parameters]
m1 = { value = 2.0, unit = "kg" }
k1 = { value = 800.0, unit = "N/m" }
c1 = { value = 2.0, unit = "N s/m" }
m2 = { value = 1.0, unit = "kg" }
k2 = { value = 1500.0, unit = "N/m" }
c2 = { value = 1.0, unit = "N s/m" }
[[body]]
name = "cart1"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m1"
[body.dof]
cart1_tx = { stiffness = "k1", damping = "c1" }
[[body]]
name = "cart2"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m2"
[body.dof]
cart2_tx = { stiffness = "k2", damping = "c2" }
"""


def test_the_channel_that_would_separate_what_the_record_cannot(build_model, workdir):
    """Two uncoupled carts, only the first measured: the second's spring and damper change
    nothing the record holds -- named as not fixed by it, and the second cart's coordinate
    named as the channel that would tell them apart (frequency against decay)."""
    model = build_model(TWO_CARTS, "two_carts")
    (workdir / "two_carts.toml").write_text(TWO_CARTS)
    data = synthetic_measurement(model, np.arange(0, 3, 1 / 200), ["cart1_tx"],
                                 x0={"cart1_tx": 0.05, "cart2_tx": 0.03},
                                 params={"k1": 900.0}, noise=NOISE, seed=3)
    d = diagnose(workdir / "two_carts.toml", data, cache_dir=workdir / "cache",
                 candidates=[], uncertain=["k1", "k2", "c2"], x0={"cart2_tx": 0.03})
    sure = d.refit["uncertainty"]
    assert d.refit["parameters"]["k1"] == pytest.approx(900.0, rel=1e-3)
    assert sure["unidentifiable"] == ["k2", "c2"]
    (sep,) = sure["separating"]
    assert sep["parameters"] == ["k2", "c2"] and sep["channel"] == "cart2_tx"
    assert sep["separation"] > 0.5 and sep["measured_separation"] < sep["separation"]
    assert "measuring cart2_tx would tell k2 from c2" in d.summary()
