"""Model vs measurement: compare, formats and their errors."""
import numpy as np
import pytest
from conftest import OSCILLATOR_RIG, SDOF

import kanegen
from kanegen.errors import InputError
from kanegen.measure import compare, read_measurement, synthetic_measurement

# the shared oscillator rig (conftest) as 'a mass on a spring and damper, driven by a measured
# force': 2 kg, 800 N/m, 4 N s/m
C = {"c": 4.0}


@pytest.fixture(scope="module")
def osc(oscillator):
    return oscillator


def make_data(model, path, params=None, noise=0.0, seed=0, t_end=4.0, fs=200):
    """A driven record: 5 N at 2 Hz on 'drive' for 3 s (a measured input column), the cart's
    position with ``noise`` x its standard deviation."""
    t = np.arange(0, t_end, 1 / fs)
    drive = 5 * np.sin(2 * np.pi * 2.0 * t) * (t < 3)
    data = synthetic_measurement(model, t, ["cart_tx"], {"drive": drive},
                                 params={**C, **(params or {})}, noise=noise, seed=seed, path=path)
    return t, drive, data.channels["cart_tx"]


def test_model_agrees_with_its_own_data(osc, tmp_path):
    make_data(osc, tmp_path / "d.csv", noise=0.01)
    cmp = compare(osc, tmp_path / "d.csv", params=C)
    assert cmp.per_channel["cart_tx"]["error"] == pytest.approx(0.01, rel=0.15)


def test_wrong_stiffness_shows_up(osc, tmp_path):
    make_data(osc, tmp_path / "d.csv", params={"k": 1000.0})
    cmp = compare(osc, tmp_path / "d.csv", params=C)
    assert cmp.error > 0.3
    d = cmp.to_dict()
    assert d["failures"][0]["channel"] == "cart_tx"
    png = tmp_path / "report.png"
    cmp.plot(png)
    assert png.stat().st_size > 2000


def test_output_channels_and_cli_json(osc, tmp_path, capsys):
    t, drive, x = make_data(osc, tmp_path / "d.csv")
    # the record (the fits' integrator on the sampled input) is the adaptive simulation's
    res = kanegen.simulate(osc, (0, t[-1]), params=C, t_eval=t,
                           inputs={"drive": lambda tk: float(np.interp(tk, t, drive))})
    assert np.sqrt(np.mean((x - res["cart_tx"]) ** 2)) < 1e-3 * np.sqrt(np.mean(x ** 2))
    from kanegen.cli import main
    toml = tmp_path / "oscillator.toml"
    toml.write_text(OSCILLATOR_RIG)
    assert main(["compare", str(toml), str(tmp_path / "d.csv"), "--param", "c=4", "--json"]) == 0
    import json
    out = json.loads(capsys.readouterr().out)
    assert out["baseline"]["error"] < 1e-3 and "cart_tx" in out["baseline"]["per_channel"]


def test_synthetic_frf_record(osc, tmp_path):
    """synthetic_measurement(frf=True) at the base-excited oscillator's values: the receptance
    1 / (k - w^2 m + i w c) (m/N) and the transmissibility (k + i w c) / (k - w^2 m + i w c) of
    the absolute acceleration, as read_measurement reads the file back; complex noise of the
    given fraction of each channel's rms magnitude."""
    m, k, c = SDOF["m"], SDOF["k"], SDOF["c"]
    f = np.linspace(0.5, 30.0, 200)
    w = 2 * np.pi * f
    path = tmp_path / "frf.csv"
    names = ["cart_tx/drive", "cart_acc/ground_acceleration"]
    rec = synthetic_measurement(osc, f, names, params=SDOF, path=path, frf=True)
    assert rec.kind == "frequency" and list(rec.channels) == names and rec.source == str(path)
    Z = k - w ** 2 * m + 1j * w * c
    np.testing.assert_allclose(rec.channels["cart_tx/drive"], 1 / Z, rtol=1e-10)
    np.testing.assert_allclose(rec.channels["cart_acc/ground_acceleration"], (k + 1j * w * c) / Z,
                               rtol=1e-10)
    back = read_measurement(path, osc)
    assert back.kind == "frequency" and np.array_equal(back.x, f)
    for name in names:
        np.testing.assert_array_equal(back.channels[name], rec.channels[name])
    assert compare(osc, path, params=SDOF).error < 1e-9
    noisy = synthetic_measurement(osc, f, names, params=SDOF, noise=0.05, seed=3, frf=True)
    for name in names:
        H, Hn = rec.channels[name], noisy.channels[name]
        rel = np.sqrt(np.mean(np.abs(Hn - H) ** 2) / np.mean(np.abs(H) ** 2))
        assert rel == pytest.approx(0.05, rel=0.15)
        re, im = (Hn - H).real, (Hn - H).imag
        assert np.std(re) == pytest.approx(np.std(im), rel=0.3)   # both parts alike
    again = synthetic_measurement(osc, f, names, params=SDOF, noise=0.05, seed=3, frf=True)
    assert np.array_equal(again.channels[names[0]], noisy.channels[names[0]])
    with pytest.raises(InputError, match="takes no inputs, x0"):
        synthetic_measurement(osc, f, names, x0={"cart_tx": 0.1}, frf=True)
    with pytest.raises(InputError, match="unknown input 'shaker'"):
        synthetic_measurement(osc, f, ["cart_tx/shaker"], frf=True)
    with pytest.raises(InputError, match="increase strictly"):
        synthetic_measurement(osc, f[::-1], names, frf=True)


@pytest.mark.parametrize("text, words", [
    ("t,cart_x\n" + "".join(f"{i/100},{0.1}\n" for i in range(40)), "unknown channel"),
    ("t,cart_tx\n" + "".join(f"{(i if i != 5 else 4.5)/100},0.1\n" for i in range(40)),
     "not uniformly sampled"),
    ("t,cart_tx\n" + "".join(f"{i/100},{'nan' if i == 7 else 0.1}\n" for i in range(40)),
     "NaN or empty value"),
    ("t,cart_tx\n0,0\n0.1,0\n", "only 2 samples"),
    ("t,cart_tx\n" + "".join(f"{(40 - i)/100},0.1\n" for i in range(40)), "must increase"),
    ("time,cart_tx\n0,0\n", "first column must be 't'"),
])
def test_bad_measurement_files(osc, tmp_path, text, words):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=words) as info:
        read_measurement(path, osc)
    assert str(path) in str(info.value)


def test_angle_in_degrees_is_caught(tmp_path):
    model = kanegen.load("pendulum")
    path = tmp_path / "deg.csv"
    path.write_text("t,bob_ry\n" + "".join(f"{i/100},{30 * np.sin(i / 5):.4f}\n"
                                           for i in range(40)).replace("30", "100"))
    np.savetxt(path, np.column_stack([np.arange(40) / 100, 100 * np.sin(np.arange(40) / 5)]),
               delimiter=",", header="t,bob_ry", comments="")
    with pytest.raises(InputError, match="were degrees written"):
        read_measurement(path, model)


def test_known_initial_state_is_used_as_given(tmp_path):
    """The pendulum released from rest at 1.22 rad: compare with x0 known and nothing fitted
    reproduces simulate() from that state exactly (the 'model as given' overlay starts at
    1.22 rad, where a fitted start on a noisy record need not); with the angle known and the
    rate fitted, the angle still starts as given. Unknown names and frequency data refuse."""
    from kanegen.measure import compare
    model = kanegen.load("pendulum")
    t = np.arange(0, 4, 1 / 100)
    start = {"bob_ry": 1.22, "bob_ry_rate": 0.0}
    data = synthetic_measurement(model, t, ["bob_ry"], x0=start, noise=0.02, seed=3)
    exact = kanegen.simulate(model, t, x0=start, method="dopri")   # the fits' engine
    cmp = compare(model, data, x0=start, fit_x0=False)
    np.testing.assert_allclose(cmp.model["bob_ry"], exact["bob_ry"], rtol=0, atol=1e-12)
    assert cmp.error == pytest.approx(0.02, rel=0.2)       # the noise alone
    part = compare(model, data, x0={"bob_ry": 1.22})       # its rate fitted
    assert part.model["bob_ry"][0] == 1.22
    with pytest.raises(InputError, match="'bob_rx' is not a coordinate.*bob_ry"):
        compare(model, data, x0={"bob_rx": 1.0})
    with pytest.raises(InputError, match="not a number"):
        compare(model, data, x0={"bob_ry": "one"})


def test_known_initial_state_from_the_cli(tmp_path, capsys):
    import json

    from kanegen.cli import main
    model = kanegen.load("pendulum")
    path = tmp_path / "swing.csv"
    synthetic_measurement(model, np.arange(0, 2, 1 / 100), ["bob_ry"], x0={"bob_ry": 1.22},
                          noise=0.0, path=path)
    assert main(["compare", "pendulum", str(path), "--x0", "bob_ry=1.22,bob_ry_rate=0",
                 "--fit-x0", "no", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["baseline"]["error"] < 1e-6
    assert main(["compare", "pendulum", str(path), "--x0", "bob_ry:1.22"]) == 1
    assert "--x0: expected NAME=VALUE" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["time", "frequency"])
@pytest.mark.parametrize("law", ["additive", "proportional"])
def test_noise_level_additive_and_proportional(osc, kind, law):
    """The noise level diagnose judges fits by, on records whose noise is known: 1 % of the
    channel's rms at every sample (additive), or 1 % of the sample's own size (proportional:
    1 % of |H| at each line of an FRF, of |y| in time) -- whose rms relative to the channel's
    rms is 1 % too, the NRMSE a perfect model leaves."""
    from kanegen.measure import Measurement
    from kanegen.measure.diagnose import frf_noise_level, noise_level
    rng = np.random.default_rng(8)
    if kind == "frequency":
        f = np.linspace(1.0, 12.0, 400)
        clean = synthetic_measurement(osc, f, ["cart_tx/drive"], frf=True).channels
        y = clean["cart_tx/drive"]
        z = (rng.normal(size=len(f)) + 1j * rng.normal(size=len(f))) / np.sqrt(2)
    else:
        t = np.arange(0, 3, 1 / 200)
        y = synthetic_measurement(osc, t, ["cart_tx"], x0={"cart_tx": 0.05}).channels["cart_tx"]
        z = rng.normal(size=len(t))
    size = np.abs(y) if law == "proportional" else np.sqrt(np.mean(np.abs(y) ** 2))
    noisy = y + 0.01 * size * z
    truth = np.sqrt(np.mean(np.abs(noisy - y) ** 2) / np.mean(np.abs(y) ** 2))
    data = Measurement(kind, f if kind == "frequency" else t, {"c": noisy})
    level = frf_noise_level(data) if kind == "frequency" else noise_level(data)
    assert level == pytest.approx(truth, rel=0.25)
