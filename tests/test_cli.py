"""The kanegen console script."""
import json
import subprocess
import sys

import pytest

from kanegen.cli import main


def test_info_json(capsys):
    assert main(["info", "human13", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert len(info["coordinates"]) == 78 and info["lower_body_L1"][10] == 10


def test_generate_out(tmp_path, capsys):
    assert main(["generate", "double_pendulum", "--out", str(tmp_path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (tmp_path / "double_pendulum" / "double_pendulum.c").is_file()
    assert info["coordinates"] == 2


def test_simulate_csv_and_plot(tmp_path, capsys):
    csv, png = tmp_path / "h.csv", tmp_path / "h.png"
    assert main(["simulate", "double_pendulum", "--t", "0", "1", "--x0", "theta1=0.3",
                 "--csv", str(csv), "--plot", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["samples"] == 501 and csv.is_file() and png.stat().st_size > 1000


@pytest.mark.parametrize("argv, words", [
    (["info", "no_such_model"], "no model file 'no_such_model'"),
    (["simulate", "pendulum", "--param", "mass=2"], "no parameter 'mass'"),
    (["simulate", "pendulum", "--param", "m=heavy"], "is not a number"),
])
def test_user_errors_are_one_line(argv, words):
    proc = subprocess.run([sys.executable, "-m", "kanegen", *argv], capture_output=True, text=True)
    assert proc.returncode == 1
    assert words in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_modes_and_frf_commands(tmp_path, capsys):
    png = tmp_path / "modes.png"
    assert main(["modes", "double_pendulum", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["modes"]) == 2 and png.stat().st_size > 1000
    png = tmp_path / "frf.png"
    assert main(["frf", "human13", "--input", "ground_acceleration", "--output",
                 "head.acceleration.z", "--f", "0.5:20:50", "--json", "--plot", str(png)]) == 0
    (resp,) = json.loads(capsys.readouterr().out)
    assert len(resp["magnitude"]) == 50 and resp["magnitude"][0] == pytest.approx(1.0, abs=0.3)
    assert main(["frf", "human13", "--input", "ground_acceleration", "--output", "head.z"]) == 1


def test_check_ladder_passes_on_bundled_models(capsys):
    assert main(["check", "double_pendulum", "--reference", "--json"]) == 0
    rungs = json.loads(capsys.readouterr().out)
    assert len(rungs) == 5 and all(r["passed"] for r in rungs)
    energy = next(r for r in rungs if r["check"].startswith("energy"))
    assert energy["value"] < 1e-8


def test_reduce_command(capsys):
    assert main(["reduce", "human13", "--input", "ground_acceleration", "--output",
                 "head.acceleration.z", "--order", "6", "--method", "bt", "--json"]) == 0
    out = capsys.readouterr().out
    assert "bt" in out or "balanced" in out


def test_generate_writes_into_the_current_folder_and_guards_what_it_did_not_write(
        tmp_path, capsys, monkeypatch):
    """`kanegen generate my_model.toml` writes ./generated/<name>/ of the current folder; a
    model file named like a bundled model cannot overwrite the installed one, and a folder
    kanegen did not write is left alone."""
    from pathlib import Path

    import kanegen.generated as gen

    import kanegen
    text = (Path(kanegen.__file__).parent / "models" / "double_pendulum.toml").read_text()
    (tmp_path / "my_model.toml").write_text(text.replace("value = 9.81", "value = 1.62"))
    monkeypatch.chdir(tmp_path)
    installed = Path(gen.__path__[0]) / "double_pendulum"
    before = {p.name: p.read_bytes() for p in installed.iterdir() if p.is_file()}
    assert main(["generate", "my_model.toml", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert Path(info["folder"]).resolve() == (tmp_path / "generated" / "double_pendulum")
    assert "1.62" in (tmp_path / "generated" / "double_pendulum" / "equations.txt").read_text()
    assert main(["generate", "my_model.toml"]) == 0      # its own folder: rewritten
    capsys.readouterr()
    assert main(["generate", "my_model.toml", "--out", str(installed.parent)]) == 1
    err = capsys.readouterr().err
    assert "installed bundled model 'double_pendulum'" in err and len(err.splitlines()) == 1
    mine = tmp_path / "mine" / "double_pendulum"
    mine.mkdir(parents=True)
    (mine / "notes.txt").write_text("my notes")
    assert main(["generate", "my_model.toml", "--out", "mine"]) == 1
    err = capsys.readouterr().err
    assert "was not written by kanegen" in err and len(err.splitlines()) == 1
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    assert {p.name: p.read_bytes() for p in installed.iterdir() if p.is_file()} == before
