"""Stage 6: build — compile a generated model folder into an importable extension.

Bundled models in the repo's ``generated/`` are compiled by ``pip install .`` (setup.py) and
import as ``kanegen.generated.<name>``. A user's own model is generated and compiled on demand
into a cache folder keyed by the sha256 of the generated code
(``$KANEGEN_CACHE`` or ``~/.cache/kanegen``), so a changed model never reuses a stale build and
an unchanged one is not rebuilt. Compiler failures raise :class:`BuildError` carrying the
compiler's own output.
"""
from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from .errors import BuildError, ModelError

# No -ffast-math: it changes results (a trap Pinocchio users hit).
EXTRA_COMPILE_ARGS = ["-O2", "-Wno-unused-variable", "-Wno-unused-function",
                      "-Wno-unused-but-set-variable"]


def cache_root() -> Path:
    return Path(os.environ.get("KANEGEN_CACHE", Path.home() / ".cache" / "kanegen"))


def extension_suffix() -> str:
    return importlib.machinery.EXTENSION_SUFFIXES[0]


def _setup_script(name: str) -> str:
    from .codegen import _load
    return _load("build_setup.py.tmpl").replace("${name}", name).replace(
        "${compile_args}", repr(EXTRA_COMPILE_ARGS))


def build_folder(folder, quiet=True) -> Path:
    """Compile ``folder/_kernels.pyx`` (a generated model folder) in a cache folder keyed by
    the code hash; returns the path of the compiled extension."""
    from .codegen import code_hash
    folder = Path(folder)
    if not (folder / "_kernels.pyx").is_file():
        raise ModelError("not a generated model folder (no _kernels.pyx)", str(folder))
    name = folder.name
    key = code_hash(folder)[:20]
    target = cache_root() / f"{name}-{key}"
    so = target / f"_kernels{extension_suffix()}"
    if so.is_file():
        return so
    tmp = target.with_name(target.name + f".tmp{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    shutil.copytree(folder, tmp, ignore=shutil.ignore_patterns("*.so", "_kernels.c", "build", "__pycache__"))
    (tmp / "kg_build_setup.py").write_text(_setup_script(name))
    proc = subprocess.run([sys.executable, "kg_build_setup.py", "build_ext", "--inplace"],
                          cwd=tmp, capture_output=True, text=True)
    built = tmp / so.name
    if proc.returncode != 0 or not built.is_file():
        output = (proc.stdout[-4000:] + "\n" + proc.stderr[-8000:]).strip()
        shutil.rmtree(tmp, ignore_errors=True)
        raise BuildError(f"compiling model '{name}' failed (sources in {folder})", output)
    shutil.rmtree(tmp / "build", ignore_errors=True)
    if target.exists():  # another process won the race; keep theirs
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        tmp.rename(target)
    return so


def import_extension(so_path, name: str):
    """Import a compiled ``_kernels`` extension from a file path under a unique name."""
    so_path = Path(so_path)
    modname = f"kanegen_cache_{so_path.parent.name.replace('-', '_').replace('.', '_')}._kernels"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, so_path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules[modname] = module
    return module


def bundled_names() -> list:
    try:
        import kanegen.generated as gen
    except ImportError:
        return []
    return sorted(p.name for p in Path(gen.__path__[0]).iterdir()
                  if p.is_dir() and (p / "__init__.py").is_file())


def load(name_or_path, out_dir=None, rebuild=False):
    """A :class:`~kanegen.runtime.CompiledModel` from a bundled model name, a model file
    (.toml: generated into ``out_dir`` or the cache, then built) or a generated folder."""
    from .runtime import CompiledModel
    target = Path(str(name_or_path))
    if target.suffix == ".toml" or target.is_file():
        from .codegen import generate
        from .model import read_model
        model = read_model(target)
        # keyed on the model file's hash: two different files naming the same model never
        # overwrite each other's sources
        out = Path(out_dir) if out_dir else cache_root() / "generated" / model.source_hash[:16]
        folder = generate(model, out)
        return CompiledModel(import_extension(build_folder(folder), model.name))
    if target.is_dir():
        return CompiledModel(import_extension(build_folder(target), target.name))
    name = str(name_or_path)
    try:
        mod = importlib.import_module(f"kanegen.generated.{name}")
        return mod.model
    except ImportError:
        pass
    # running from a checkout without an installed build: compile the committed sources
    repo_generated = Path(__file__).resolve().parent.parent / "generated" / name
    if repo_generated.is_dir():
        return CompiledModel(import_extension(build_folder(repo_generated), name))
    from .errors import did_you_mean
    raise ModelError(f"no bundled model named '{name}'{did_you_mean(name, bundled_names())}; "
                     f"bundled: {', '.join(bundled_names()) or 'none'} (or give a .toml path)")


def python_include() -> str:
    return sysconfig.get_paths()["include"]
