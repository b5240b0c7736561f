"""Generated code: deterministic, up to date with the committed generated/, readable."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from kanegen.codegen import render
from kanegen.derive.kane import derive
from kanegen.model import read_model

REPO = Path(__file__).resolve().parent.parent
BUNDLED = sorted(p.stem for p in (REPO / "kanegen" / "models").glob("*.toml"))


@pytest.mark.parametrize("name", BUNDLED)
def test_committed_generated_matches_fresh_generation(name):
    files = render(derive(read_model(REPO / "kanegen" / "models" / f"{name}.toml")))
    folder = REPO / "generated" / name
    on_disk = {p.name for p in folder.iterdir()
               if p.is_file() and p.name != "_kernels.c" and not p.name.endswith(".so")}
    assert on_disk == set(files), f"generated/{name} has stale or missing files"
    for fname, text in files.items():
        assert (folder / fname).read_text() == text, (
            f"generated/{name}/{fname} differs from a fresh generation: run "
            f"`kanegen generate kanegen/models/{name}.toml`")


def test_generation_is_identical_under_different_hash_seeds(tmp_path):
    model = REPO / "kanegen" / "models" / "chain4.toml"
    outs = []
    for seed in ("0", "12345"):
        out = tmp_path / seed
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-m", "kanegen", "generate", str(model), "--out", str(out)],
                       check=True, env=env, capture_output=True)
        outs.append({p.name: p.read_bytes() for p in (out / "chain4").iterdir()})
    assert outs[0] == outs[1]


def test_generated_code_names_and_header():
    text = (REPO / "generated" / "human13" / "human13_model.h").read_text()
    assert "sha256" in text and "SymPy" in text and "Cython" in text
    assert "p_k_seat_z" in text and "q_head_rx" in text      # names from the model
    assert "input_0" not in text
    listing = (REPO / "generated" / "human13" / "equations.txt").read_text()
    assert "[body head] parent neck" in listing
