"""The build cache under concurrency, interruption and damage, and the bundled models'
extensions checked against their sources."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import kanegen
from kanegen.build import build_folder, import_extension
from kanegen.codegen import generate, sources_hash
from kanegen.errors import BuildError, ModelError
from kanegen.model import read_model


def model_text(k1):
    """The two-mass chain of the closed-form tests with its own k1 (N/m): each value a new
    build, as a new model would be."""
    from test_closed_form import SPRING_MASS
    return SPRING_MASS.replace("k1 = 300.0", f"k1 = {k1}")

# counts compilations into a file, then builds: run in separate processes. With
# KG_TEST_COMPILE_DELAY the compile waits that long first: a kill then lands inside it, as it
# would inside a long gcc run (a small model compiles in a fraction of a second)
SLOW_COMPILE = textwrap.dedent("""
    import os, sys, time, kanegen.build as b
    original = b._compile
    def counted(*a):
        with open(os.environ["KG_TEST_COUNTER"], "a") as fh:
            fh.write("compile\\n")
        end = time.time() + float(os.environ.get("KG_TEST_COMPILE_DELAY", "0"))
        while time.time() < end:    # short sleeps: a signal is acted on within 50 ms
            time.sleep(0.05)
        return original(*a)
    b._compile = counted
""")
BUILDER = SLOW_COMPILE + "print(b.build_folder(sys.argv[1]))\n"
CLI = SLOW_COMPILE + "from kanegen.cli import main\nsys.exit(main(sys.argv[1:]))\n"


def _folder(tmp_path, stiffness):
    path = tmp_path / f"m{stiffness}.toml"
    path.write_text(model_text(stiffness))
    return generate(read_model(path), tmp_path / f"gen{stiffness}")


def _spawn(folder, counter, cache, delay=0.0):
    env = dict(os.environ, KANEGEN_CACHE=str(cache), KG_TEST_COUNTER=str(counter),
               KG_TEST_COMPILE_DELAY=str(delay))
    return subprocess.Popen([sys.executable, "-c", BUILDER, str(folder)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_compile(counter, proc):
    deadline = time.time() + 120
    while not (counter.is_file() and "compile" in counter.read_text()) and time.time() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(0.2)                                       # inside the compile now


def test_two_processes_building_one_model_compile_it_once(tmp_path):
    folder, counter, cache = _folder(tmp_path, 101.0), tmp_path / "count", tmp_path / "cache"
    procs = [_spawn(folder, counter, cache) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    assert outs[0][0] == outs[1][0]                       # the same extension
    assert counter.read_text().count("compile") == 1
    assert not list(cache.glob(".*.tmp*"))                # nothing half-written left


def test_killed_build_leaves_no_entry_and_rebuilds(tmp_path, monkeypatch):
    folder, counter, cache = _folder(tmp_path, 102.0), tmp_path / "count", tmp_path / "cache"
    proc = _spawn(folder, counter, cache, delay=60)
    _wait_for_compile(counter, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    entries = [p for p in cache.iterdir() if p.is_dir() and not p.name.startswith(".")]
    assert entries == []                                  # never published
    monkeypatch.setenv("KANEGEN_CACHE", str(cache))
    so = build_folder(folder)
    assert so.is_file() and not list(cache.glob(".*.tmp*"))
    from kanegen.loader import compiled_from_folder
    model = compiled_from_folder(folder)
    assert model.parameters["k1"] == 102.0 and model.kernels.module.__file__ == str(so)


def test_corrupted_extension_is_detected_and_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("KANEGEN_CACHE", str(tmp_path / "cache"))
    folder = _folder(tmp_path, 103.0)
    so = build_folder(folder)
    size = so.stat().st_size
    with open(so, "r+b") as fh:                            # truncated: would crash on import
        fh.truncate(size // 3)
    assert build_folder(folder) == so and so.stat().st_size == size
    manifest = json.loads((so.parent / "kg_build.json").read_text())
    assert manifest["model"] == "two_mass"
    with pytest.raises(BuildError, match="is model 'two_mass', not 'other'"):
        import_extension(so, "other")


def test_unwritable_cache_is_one_clear_error(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    monkeypatch.setenv("KANEGEN_CACHE", str(blocker / "cache"))
    with pytest.raises(BuildError) as info:
        build_folder(_folder(tmp_path, 104.0))
    assert "KANEGEN_CACHE" in str(info.value) and "\n" not in str(info.value)


def test_a_relative_cache_path_builds(tmp_path, monkeypatch):
    # the compiler runs inside the build folder: a relative path must not reach it as such
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("KANEGEN_CACHE", "relative-cache")
    so = build_folder(_folder(tmp_path, 105.0))
    assert so.is_file() and so.is_relative_to(tmp_path / "relative-cache")


def test_empty_cache_variable_means_the_default(monkeypatch):
    monkeypatch.setenv("KANEGEN_CACHE", "")
    assert kanegen.build.cache_root() == Path.home() / ".cache" / "kanegen"


@pytest.mark.parametrize("name", kanegen.build.bundled_names())
def test_installed_bundled_extensions_match_their_sources(name):
    import importlib
    mod = importlib.import_module(f"kanegen.generated.{name}")
    assert mod._kernels.SOURCES_SHA256 == sources_hash(Path(mod.__file__).parent)
    cs = importlib.import_module(f"kanegen.generated.{name}._kernels_cs")
    assert cs.SOURCES_SHA256 == mod._kernels.SOURCES_SHA256


def test_stale_bundled_extension_is_never_used(monkeypatch):
    """Sources regenerated after the install: load() builds the current sources instead."""
    import kanegen.codegen
    monkeypatch.setattr(kanegen.codegen, "sources_hash", lambda folder: "regenerated")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = kanegen.load("pendulum")
    assert any("changed since" in str(w.message) for w in caught)
    import kanegen.generated.pendulum as installed
    assert model.kernels.module is not installed._kernels and model.coordinates == ["bob_ry"]


def test_generate_refuses_folders_it_did_not_write(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(model_text(1.0))
    mine = tmp_path / "out" / "two_mass"
    mine.mkdir(parents=True)
    (mine / "notes.txt").write_text("my notes")
    with pytest.raises(ModelError, match="not written by kanegen"):
        generate(read_model(path), tmp_path / "out")
    assert (mine / "notes.txt").read_text() == "my notes"


def test_a_user_file_named_like_a_bundled_model_cannot_overwrite_it(tmp_path):
    import kanegen.generated as gen
    text = (Path(kanegen.__file__).parent / "models" / "pendulum.toml").read_text()
    user = tmp_path / "pendulum.toml"
    user.write_text(text.replace("value = 9.81", "value = 1.62"))
    installed = Path(gen.__path__[0])
    before = {p.name: p.read_bytes() for p in (installed / "pendulum").iterdir() if p.is_file()}
    with pytest.raises(ModelError, match="installed bundled model 'pendulum'"):
        generate(read_model(user), installed)
    assert {p.name: p.read_bytes() for p in (installed / "pendulum").iterdir()
            if p.is_file()} == before


def test_ctrl_c_during_a_build_says_so_and_leaves_the_cache_clean(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(model_text(105.0))
    cache = tmp_path / "cache"
    counter = tmp_path / "count"
    env = dict(os.environ, KANEGEN_CACHE=str(cache), KG_TEST_COUNTER=str(counter),
               KG_TEST_COMPILE_DELAY="60")
    # a terminal's Ctrl-C: SIGINT at its default in the child, whatever the test runner's
    # worker set (a disposition of "ignored" is inherited, and Python then never raises)
    proc = subprocess.Popen([sys.executable, "-c", CLI, "build", str(path)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _wait_for_compile(counter, proc)
    ignored = int(next(line.split()[1] for line in open(f"/proc/{proc.pid}/status")
                       if line.startswith("SigIgn")), 16)
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f"no exit after SIGINT (SIGINT ignored: {bool(ignored & 2)}); "
                             f"stdout {out[-500:]!r} stderr {err[-2000:]!r}") from None
    assert proc.returncode == 130, (out, err)
    assert "interrupted" in err and "Traceback" not in err
    assert not list(cache.glob(".*.tmp*"))
    assert [p for p in cache.iterdir() if p.is_dir() and not p.name.startswith(".")] in (
        [], [cache / "generated"])


def test_complex_step_copy_is_built_only_when_a_derivative_is_asked_for(tmp_path, monkeypatch):
    """A model that is only evaluated and integrated in its nonlinear form never compiles its
    complex-step copy; the first linearisation builds it, from the sources the real kernels
    were built from, into the same cache entry."""
    monkeypatch.setenv("KANEGEN_CACHE", str(tmp_path / "cache"))
    from kanegen.loader import compiled_from_folder
    folder = _folder(tmp_path, 106.0)
    model = compiled_from_folder(folder)
    entry = Path(model.kernels.module.__file__).parent
    model.mass_matrix([0.01, 0.0])
    kanegen.simulate(model, (0.0, 0.5), x0=[0.01, 0.0, 0.0, 0.0], method="dopri", linear=False)
    estimate = model.jacobian(0.0, [0.01, 0.0, 0.0, 0.0], exact=False)   # central differences
    assert not model.kernels.complex_loaded
    assert [p.name.split(".")[0] for p in entry.glob("*.so")] == ["_kernels"]
    lin = model.linearize()
    assert model.kernels.complex_loaded
    np.testing.assert_allclose(estimate, model.jacobian(0.0, [0.01, 0.0, 0.0, 0.0]),
                               rtol=1e-7, atol=1e-7)
    assert sorted(p.name.split(".")[0] for p in entry.glob("*.so")) == ["_kernels", "_kernels_cs"]
    manifest = json.loads((entry / "kg_build.json").read_text())
    assert sorted(manifest["extensions"]) == sorted(p.name for p in entry.glob("*.so"))
    np.testing.assert_allclose(lin.K, [[106.0, 0.0], [0.0, 200.0]], rtol=1e-12, atol=1e-9)


def test_wrapper_refuses_arrays_of_the_wrong_length():
    """The one wrapper checks every length before the C sees it: a short array is a
    ValueError naming the argument, never a write out of bounds."""
    model = kanegen.load("double_pendulum")
    p = model.param_vector()
    with pytest.raises(ValueError, match="q needs 2 values, got 1"):
        model.kernels.mass_matrix(np.zeros(1), p, 0.0, np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"M needs shape \(2, 2\), got \(1, 2\)"):
        model.kernels.mass_matrix(np.zeros(2), p, 0.0, np.zeros((1, 2)))
    with pytest.raises(ValueError, match="p needs 5 values"):
        model.kernels.rhs_inputs(0.0, np.zeros(4), p[:2].copy(), np.zeros(1), np.zeros(4))
    with pytest.raises(ValueError, match="jacobian needs shape"):
        model.kernels.rhs_jacobian(0.0, np.zeros(4), p, np.zeros(1), np.zeros((4, 3)))


def test_the_rhs_call_path_reads_arrays_in_place_and_checks_them():
    """model.rhs(t, x), model.rhs(t, x, p) and the solve_ivp callable read contiguous float64
    arrays without copying (the per-call path, issue 13) and give the general path's numbers;
    lists and other dtypes are converted; a wrong length or shape is a ValueError."""
    model = kanegen.load("double_pendulum")
    p = model.param_vector()
    x = np.array([0.3, -0.2, 0.1, 0.4])
    general = model.rhs(0.0, x, {})            # the general path: a parameter dictionary
    for got in (model.rhs(0.0, x), model.rhs(0.0, x, p), model.rhs_function()(0.0, x),
                model.rhs(0.0, list(x), list(p)),
                model.rhs(0.0, np.stack([x, x], axis=1)[:, 0])):   # a strided view
        np.testing.assert_array_equal(got, general)
    np.testing.assert_allclose(model.rhs(0.0, x.astype(np.float32)), general, rtol=1e-5)
    f = model.rhs_function()
    assert f(0.0, x) is not f(0.0, x)          # a new array each call: solve_ivp keeps one
    with pytest.raises(ValueError, match="x needs 4 values, got 3"):
        model.rhs(0.0, x[:3])
    with pytest.raises(ValueError, match=r"in one dimension, got shape \(2, 2\)"):
        f(0.0, x.reshape(2, 2))
    with pytest.raises(ValueError, match="p needs 5 values, got 2"):
        model.rhs(0.0, x, p[:2].copy())


def test_a_model_file_is_derived_once(tmp_path, monkeypatch):
    """The second load of an unchanged model file reuses its generated sources and its build:
    no derivation, no compile. An edited file, a damaged source or rebuild=True derive
    again."""
    monkeypatch.setenv("KANEGEN_CACHE", str(tmp_path / "cache"))
    import kanegen.codegen.files as files
    path = tmp_path / "m.toml"
    path.write_text(model_text(107.0))
    first = kanegen.load(path)
    calls = []
    original = files.derive
    monkeypatch.setattr(files, "derive", lambda model: calls.append(model.name) or original(model))
    again = kanegen.load(path)
    assert calls == [] and again.parameters["k1"] == 107.0
    assert again.kernels.module is first.kernels.module                # the same build
    folder = Path(again.kernels.module.__file__)   # the cache entry, not the generated folder
    generated = next((tmp_path / "cache" / "generated").iterdir()) / "two_mass"
    header = generated / "two_mass_model.h"
    header.write_text(header.read_text() + "\n/* edited */\n")          # a hand edit
    kanegen.load(path)
    assert calls == ["two_mass"] and "edited" not in header.read_text()
    kanegen.load(path, rebuild=True)
    assert calls == ["two_mass", "two_mass"] and folder.is_file()
    path.write_text(model_text(108.0))                                   # a new file
    assert kanegen.load(path).parameters["k1"] == 108.0 and len(calls) == 3
