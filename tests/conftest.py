import os
import tempfile
from pathlib import Path

import pytest

# Keep user-model builds of the test run out of the user's cache, shared across the session.
os.environ.setdefault("KANEGEN_CACHE", tempfile.mkdtemp(prefix="kanegen-test-cache-"))
# Test builds at -O0: gcc takes half the time, and without -ffast-math or FMA contraction the
# kernels compute the same bits (checked on chain4: M, rhs and Jacobian). CI reruns the
# numerical-agreement tests at -O2 (KANEGEN_OPT=-O2).
os.environ.setdefault("KANEGEN_OPT", "-O0")

REPO = Path(__file__).resolve().parent.parent
MODELS = REPO / "kanegen" / "models"


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def build_model(tmp_path_factory):
    """Write TOML text to a file, generate and compile it; returns the CompiledModel."""
    import kanegen
    cache = {}

    def _build(text, name="model"):
        if text in cache:
            return cache[text]
        folder = tmp_path_factory.mktemp("models")
        path = folder / f"{name}.toml"
        path.write_text(text)
        model = kanegen.load(path, out_dir=folder / "generated")
        cache[text] = model
        return model
    return _build
