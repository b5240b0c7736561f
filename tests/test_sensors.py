"""Sensor faults as diagnose candidates: a delay of every channel, a channel's calibration
(gain) error and offset, found on the sweep-driven test rig with 0.5 % noise and taken out of
the record by --apply."""
import json

import numpy as np
import pytest
from conftest import OSCILLATOR, OSCILLATOR_RIG, SWING, SWING_ACCELEROMETER

import kanegen
from kanegen.cli import main
from kanegen.errors import InputError
from kanegen.measure import read_measurement, synthetic_measurement
from kanegen.measure.diagnose import add_effect_to_file, diagnose
from kanegen.measure.diagnose.sensors import corrected, distort, fractional_delay

NOISE = 0.005
T = np.arange(0, 6, 1 / 250)      # 6 s of the 1 -> 30 Hz, 10 N sweep (to 22.8 Hz) at 250 Hz


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sensors")
    # the user's model is right (2 kg, 800 N/m, 2 N s/m, driven by its own 10 N sweep): only
    # the sensors are wrong
    (d / "rig.toml").write_text(OSCILLATOR_RIG.replace('A = { value = 0.0', 'A = { value = 10.0'))
    (d / "osc.toml").write_text(OSCILLATOR)    # the cart alone: no load, no ground motion
    return d


def faulty(oscillator, fault, seed=3):
    """The rig's cart position and acceleration as sensors with ``fault`` read them, 0.5 %
    noise."""
    clean = synthetic_measurement(oscillator, T, ["cart_tx", "cart_acc"], params={"A": 10.0})
    read = distort(clean.channels, fault, clean)
    rng = np.random.default_rng(seed)
    noisy = {k: v + NOISE * np.std(v) * rng.standard_normal(len(v)) for k, v in read.items()}
    return type(clean)("time", clean.x, noisy, {}, "rig.csv")


def test_fractional_delay_is_the_signal_read_later():
    """A sine 16 samples a period, read 3.4 samples late: to 1e-3 of its amplitude (cubic
    interpolation; linear would be 2e-2 off); a whole-sample shift is exact; a delay and its
    correction give the signal back away from the ends."""
    k = np.arange(400)
    y = np.sin(2 * np.pi * k / 16)
    assert np.max(np.abs(fractional_delay(y, 3.4) - np.sin(2 * np.pi * (k - 3.4) / 16))[8:]) \
        < 1e-3
    assert np.array_equal(fractional_delay(y, 2.0)[2:], y[:-2])
    back = fractional_delay(fractional_delay(y, 3.4), -3.4)
    assert np.max(np.abs(back - y)[8:-8]) < 2e-3


def test_a_delay_of_every_channel_is_found_and_measured(oscillator, workdir):
    """4 ms of delay on both channels: no physical candidate closes the gap, the sensor ones
    are tried, the delay is fitted to 1 % with the model's own values kept, and the phase of
    the cross-spectrum says the same."""
    d = diagnose(workdir / "rig.toml", faulty(oscillator, {"sensor.delay": 0.004}),
                 cache_dir=workdir / "cache")
    assert d.verdict == "missing effect: sensor_delay"
    best = d.best
    # an encoder and an accelerometer: two groups, each its delay, both 4 ms
    for group in ("coordinates", "accelerometers"):
        name = f"sensor.delay.{group}"
        assert abs(best.parameters[name] - 0.004) < 0.08e-3
        lo, hi = best.uncertainty.parameters[name]["interval_95"]
        # (the cubic interpolation of the delayed samples leaves a bias of a few us, which
        # an interval of 0.01 ms can miss)
        assert lo < best.parameters[name] < hi and hi - lo < 0.05e-3
    assert best.shift < 0.01        # m, k, c stay the model's
    # each group's cross-spectrum with the fault-free fit says the same (3.9-4.0 ms)
    lags = {i["text"].split(" lag")[0]: i for i in best.items if i["kind"] == "phase_delay"}
    assert set(lags) == {"the accelerometers", "the coordinates"}
    assert all(i["supports"] and abs(i["value"] - 0.004) < 0.3e-3 for i in lags.values())
    assert any("sensor_delay" in n and "were tried as well" in n for n in d.notes)


def test_a_delay_of_one_group_of_channels(oscillator, workdir):
    """Only the accelerometer's chain is 5 ms late (the position encoder on time): the record
    mixes two groups, so each gets its delay -- the accelerometers' 5 ms within 2 %, the
    coordinates' within 0.1 ms of zero."""
    clean = synthetic_measurement(oscillator, T, ["cart_tx", "cart_acc"], params={"A": 10.0})
    late = distort({"cart_acc": clean.channels["cart_acc"]}, {"sensor.delay": 0.005}, clean)
    rng = np.random.default_rng(4)
    read = {"cart_tx": clean.channels["cart_tx"], "cart_acc": late["cart_acc"]}
    noisy = {k: v + NOISE * np.std(v) * rng.standard_normal(len(v)) for k, v in read.items()}
    d = diagnose(workdir / "rig.toml", type(clean)("time", T, noisy, {}, "rig.csv"),
                 cache_dir=workdir / "cache", candidates=["sensor_delay"], pairs=False)
    assert d.verdict == "missing effect: sensor_delay"
    p = d.best.parameters
    assert set(p) == {"sensor.delay.accelerometers", "sensor.delay.coordinates"}
    assert abs(p["sensor.delay.accelerometers"] / 0.005 - 1) < 0.02
    assert abs(p["sensor.delay.coordinates"]) < 1e-4


def test_a_gain_error_on_one_channel_is_located_and_written_out(oscillator, workdir,
                                                                 monkeypatch, capsys):
    """The accelerometer reads 5 % high: diagnose --apply names it (gain.cart_acc = 0.05 within
    0.002, not the position channel, whose reading would need m, k, c 5 % off), writes the
    model (unchanged physics) and the record with the gain taken out -- beside it, never over
    the measurement -- and the report compares the two at the noise level."""
    monkeypatch.chdir(workdir)
    data = faulty(oscillator, {"gain.cart_acc": 0.05})
    csv = workdir / "rig.csv"
    np.savetxt(csv, np.column_stack([data.x, data.channels["cart_tx"],
                                     data.channels["cart_acc"]]),
               delimiter=",", header="t,cart_tx,cart_acc", comments="")
    before = csv.read_text()
    main(["diagnose", "rig.toml", "rig.csv", "--candidates", "sensor_gain,sensor_offset",
          "--apply", "--report", "report", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "missing effect: sensor_gain"
    gain = out["candidates"][0]["parameters"]
    assert list(gain) == ["gain.cart_acc"] and abs(gain["gain.cart_acc"] - 0.05) < 2e-3
    assert csv.read_text() == before
    fixed = read_measurement(out["corrected_record"], oscillator)
    assert out["corrected_record"].endswith("rig_corrected.csv")
    ratio = np.std(fixed.channels["cart_acc"]) / np.std(data.channels["cart_acc"])
    assert abs(ratio * 1.05 - 1) < 2e-3
    report = json.loads((workdir / "report" / "report.json").read_text())
    assert report["mean"]["after"] < 1.5 * NOISE + 1e-3 < report["mean"]["before"]
    assert "sensor fault" in (workdir / "report" / "report.md").read_text()


def test_an_offset_is_fitted_where_it_sits(oscillator, workdir):
    """The position channel sits 2 % of its rms off: named, it is located at cart_tx and fitted
    to 2 %; taken out of the record, the record is the clean one again."""
    clean = synthetic_measurement(oscillator, T, ["cart_tx", "cart_acc"], params={"A": 10.0})
    off = 0.02 * np.std(clean.channels["cart_tx"])
    data = faulty(oscillator, {"offset.cart_tx": off})
    d = diagnose(workdir / "rig.toml", data, cache_dir=workdir / "cache",
                 candidates=["sensor_offset"], pairs=False)
    assert d.verdict == "missing effect: sensor_offset"
    assert list(d.best.parameters) == ["offset.cart_tx"]
    assert abs(d.best.parameters["offset.cart_tx"] / off - 1) < 0.05
    back = corrected(data, d.best.parameters)
    assert abs(np.mean(back.channels["cart_tx"] - clean.channels["cart_tx"])) < 0.1 * off


def test_sensor_faults_are_not_model_effects(oscillator, workdir):
    """A delay cannot show in a free response (it is a shift of the initial state): named,
    it is left out with a reason; and a sensor fault cannot be written into a model file."""
    free = synthetic_measurement(oscillator, T[:500], ["cart_tx"], x0={"cart_tx": 0.01},
                                 noise=NOISE)
    d = diagnose(workdir / "osc.toml", free, cache_dir=workdir / "cache",
                 candidates=["sensor_delay"], uncertain=[])
    assert any(n.startswith("sensor_delay: not applicable (a free response") for n in d.notes)
    with pytest.raises(InputError, match="a fault of the sensors, not an effect of the model"):
        add_effect_to_file(workdir / "rig.toml", "sensor_gain", build=False)


def test_transfer_functions_show_a_gain_and_say_what_else_fits(oscillator, workdir):
    """Measured FRFs (0.5 % noise) of the rig whose accelerometer reads 5 % high: the gain is
    found at cart_acc and the sentence says that the other reading (the position channel
    4.8 % low, with m, k, c moved as much) fits as well: the channels fix the ratio only."""
    from kanegen.measure.files import write_measurement
    f = np.linspace(0.5, 10, 200)
    chans = ["cart_tx/drive", "cart_acc/drive"]
    clean = synthetic_measurement(oscillator, f, chans, frf=True)
    read = distort(clean.channels, {"gain.cart_acc/drive": 0.05}, clean)
    rng = np.random.default_rng(1)
    noisy = {k: v + NOISE * np.sqrt(np.mean(np.abs(v) ** 2)) * (
        rng.standard_normal(len(f)) + 1j * rng.standard_normal(len(f))) / np.sqrt(2)
        for k, v in read.items()}
    path = write_measurement(type(clean)("frequency", f, noisy, {}, "frf"), workdir / "frf.csv")
    d = diagnose(workdir / "rig.toml", path, cache_dir=workdir / "cache")
    assert d.verdict == "missing effect: sensor_gain"
    assert list(d.best.parameters) == ["gain.cart_acc/drive"]
    assert abs(d.best.parameters["gain.cart_acc/drive"] - 0.05) < 2e-3
    assert "a gain at cart_tx/drive fits as well" in d.best.evidence




def test_a_tilted_accelerometer_reads_the_other_axis(workdir):
    """A pendulum swinging from 1 rad, its bob's x accelerometer tilted 0.04 rad towards z (it
    reads 4 % of the vertical acceleration): the misalignment is found at bob_acc towards z,
    not y, within 2 %, and the residual's share of the z acceleration says so."""
    from kanegen.measure.channels import channels_from, measured_inputs
    (workdir / "swing.toml").write_text(SWING + SWING_ACCELEROMETER)
    m = kanegen.load(workdir / "swing.toml")
    t = np.arange(0, 6, 1 / 100)
    clean = synthetic_measurement(m, t, ["bob_ry", "bob_acc"], x0={"bob_ry": 1.0})
    vectors = {}
    channels_from(m, clean, m.param_vector(), measured_inputs(clean), False,
                  np.array([1.0, 0.0]), 1e-10, vectors)
    read = {"bob_ry": clean.channels["bob_ry"],
            "bob_acc": clean.channels["bob_acc"] + 0.04 * vectors["bob_acc"][:, 2]}
    rng = np.random.default_rng(2)
    noisy = {k: v + NOISE * np.std(v) * rng.standard_normal(len(v)) for k, v in read.items()}
    d = diagnose(workdir / "swing.toml", type(clean)("time", t, noisy, {}, "swing"),
                 cache_dir=workdir / "cache")
    assert d.verdict == "missing effect: sensor_misalignment"
    assert list(d.best.parameters) == ["tilt.bob_acc.z"]
    assert abs(d.best.parameters["tilt.bob_acc.z"] / 0.04 - 1) < 0.02
    share = next(i for i in d.best.items if i["kind"] == "cross_axis_share")
    assert share["supports"]
