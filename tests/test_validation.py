"""Model vs measurement: compare, formats and their errors."""
import numpy as np
import pytest

import kanegen
from kanegen.errors import InputError
from kanegen.measure import compare, read_measurement

OSC = """
name = "oscillator"
description = "a mass on a spring and damper, driven by a measured force"
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 800.0, unit = "N/m" }
c = { value = 4.0, unit = "N s/m" }
[[body]]
name = "cart"
parent = "ground"
joint = "prismatic"
axis = "x"
mass = "m"
[body.dof]
cart_tx = { stiffness = "k", damping = "c" }
[[load]]
name = "drive"
body = "cart"
direction = "x"
law = { type = "constant", value = 0.0 }
[[output]]
name = "cart_acc"
body = "cart"
quantity = "acceleration"
axis = "x"
"""


@pytest.fixture(scope="module")
def osc(build_model):
    return build_model(OSC, "oscillator")


def make_data(model, path, params=None, noise=0.0, seed=0, t_end=4.0, fs=200):
    t = np.arange(0, t_end, 1 / fs)
    drive = 5 * np.sin(2 * np.pi * 2.0 * t) * (t < 3)
    res = kanegen.simulate(model, (0, t[-1]), params=params, t_eval=t,
                           inputs={"drive": lambda tk: float(np.interp(tk, t, drive))})
    rng = np.random.default_rng(seed)
    x = res["cart_tx"] + noise * np.std(res["cart_tx"]) * rng.normal(size=len(t))
    np.savetxt(path, np.column_stack([t, drive, x]), delimiter=",", header="t,drive,cart_tx",
               comments="")
    return t, x


def test_model_agrees_with_its_own_data(osc, tmp_path):
    make_data(osc, tmp_path / "d.csv", noise=0.01)
    cmp = compare(osc, tmp_path / "d.csv")
    assert cmp.per_channel["cart_tx"]["error"] == pytest.approx(0.01, rel=0.15)


def test_wrong_stiffness_shows_up(osc, tmp_path):
    make_data(osc, tmp_path / "d.csv", params={"k": 1000.0})
    cmp = compare(osc, tmp_path / "d.csv")
    assert cmp.error > 0.3
    d = cmp.to_dict()
    assert d["failures"][0]["channel"] == "cart_tx"
    png = tmp_path / "report.png"
    cmp.plot(png)
    assert png.stat().st_size > 2000


def test_output_channels_and_cli_json(osc, tmp_path, capsys):
    t, _ = make_data(osc, tmp_path / "d.csv")
    from kanegen.cli import main
    toml = tmp_path / "oscillator.toml"
    toml.write_text(OSC)
    assert main(["compare", str(toml), str(tmp_path / "d.csv"), "--json"]) == 0
    import json
    out = json.loads(capsys.readouterr().out)
    assert out["baseline"]["error"] < 1e-3 and "cart_tx" in out["baseline"]["per_channel"]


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
