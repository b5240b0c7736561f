"""Stage 4: build — compile a generated model folder into an importable extension.

Bundled models in the repo's ``generated/`` are compiled by ``pip install .`` (setup.py) and
import as ``kanegen.generated.<name>``. A user's own model is generated and compiled on demand
into a cache folder keyed by the sha256 of the generated code
(``$KANEGEN_CACHE`` or ``~/.cache/kanegen``), so a changed model never reuses a stale build and
an unchanged one is not rebuilt. Compiler failures raise :class:`BuildError` carrying the
compiler's own output.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from filelock import FileLock

from .errors import BuildError, ModelError
from .version import __version__

# No -ffast-math: it changes results (a trap Pinocchio users hit).
WARNING_ARGS = ["-Wno-unused-variable", "-Wno-unused-function", "-Wno-unused-but-set-variable"]
EXTRA_COMPILE_ARGS = ["-O2"] + WARNING_ARGS
OPT_LEVELS = ("-O0", "-O1", "-O2", "-O3", "-Os")


def compile_args() -> list:
    """The C compiler flags of on-demand builds: -O2, or the level in ``$KANEGEN_OPT``
    (-O0 .. -O3, -Os). The test suite builds at -O0 (gcc several times faster; without
    -ffast-math and FMA contraction the numbers are the same); the level is part of the
    cache key."""
    level = os.environ.get("KANEGEN_OPT", "").strip() or "-O2"
    if level not in OPT_LEVELS:
        raise BuildError(f"KANEGEN_OPT must be one of {', '.join(OPT_LEVELS)}, got {level!r}")
    return [level] + WARNING_ARGS


def cache_root() -> Path:
    """The build cache: ``$KANEGEN_CACHE`` (an empty value counts as unset) or
    ``~/.cache/kanegen``."""
    value = os.environ.get("KANEGEN_CACHE", "").strip()
    return Path(value).expanduser() if value else Path.home() / ".cache" / "kanegen"


def _writable_cache() -> Path:
    root = cache_root()
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=root, prefix=".kg-write-test", delete=True)
        probe.close()
    except OSError as exc:
        raise BuildError(f"the build cache {root} cannot be written ({exc.strerror or exc}); "
                         "set KANEGEN_CACHE to a writable folder") from None
    return root


def extension_suffix() -> str:
    return importlib.machinery.EXTENSION_SUFFIXES[0]


def _setup_script(name: str) -> str:
    from .codegen.printer import load_template
    return load_template("build_setup.py.tmpl").replace("${name}", name).replace(
        "${compile_args}", repr(compile_args()))


MANIFEST = "kg_build.json"


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _entry_ok(target: Path, so: Path, code: str) -> bool:
    """A cache entry is whole when its manifest names these sources and the extension's
    bytes still hash to what was recorded when it was built."""
    try:
        manifest = json.loads((target / MANIFEST).read_text())
        return (manifest.get("code_hash") == code and so.is_file()
                and _file_sha256(so) == manifest.get("extension_sha256"))
    except (OSError, ValueError, AttributeError):
        return False


def build_folder(folder, quiet=True) -> Path:
    """Compile ``folder/_kernels.pyx`` (a generated model folder) into the build cache, keyed
    by the hash of the generated code; returns the path of the compiled extension.

    Safe under concurrency and interruption: one lock per cache key (a second process waits
    and reuses the first one's build), the build runs in a temporary folder published by an
    atomic rename, and an entry whose extension no longer matches the hash recorded at build
    time (truncated, damaged, replaced) is rebuilt.
    """
    from .codegen.files import code_hash
    folder = Path(folder)
    if not (folder / "_kernels.pyx").is_file():
        raise ModelError("not a generated model folder (no _kernels.pyx)", str(folder))
    name = folder.name
    code = code_hash(folder)
    args = compile_args()
    if args != EXTRA_COMPILE_ARGS:    # another optimisation level is another build
        code = hashlib.sha256((code + " ".join(args)).encode()).hexdigest()
    target = cache_root() / f"{name}-{code[:20]}"
    so = target / f"_kernels{extension_suffix()}"
    if _entry_ok(target, so, code):
        return so
    root = _writable_cache()
    with FileLock(str(root / f".{target.name}.lock")):
        if _entry_ok(target, so, code):      # built by another process while we waited
            return so
        if target.exists():                  # a damaged or half-written entry
            shutil.rmtree(target, ignore_errors=True)
        for orphan in root.glob(f".{target.name}.tmp*"):   # left by a killed build
            shutil.rmtree(orphan, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".{target.name}.tmp"))
        try:
            _compile(folder, tmp, name)
            built = tmp / so.name
            (tmp / MANIFEST).write_text(json.dumps(
                {"model": name, "code_hash": code, "extension_sha256": _file_sha256(built),
                 "kanegen_version": __version__, "python": sys.version.split()[0]}, indent=1))
            tmp.rename(target)
        except BaseException:   # Ctrl-C included: leave no half-written entry behind
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    return so


def _compile(folder: Path, tmp: Path, name: str):
    shutil.copytree(folder, tmp, dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("*.so", "_kernels.c", "build", "__pycache__"))
    (tmp / "kg_build_setup.py").write_text(_setup_script(name))
    proc = subprocess.run([sys.executable, "kg_build_setup.py", "build_ext", "--inplace"],
                          cwd=tmp, capture_output=True, text=True)
    if proc.returncode != 0 or not (tmp / f"_kernels{extension_suffix()}").is_file():
        output = (proc.stdout[-4000:] + "\n" + proc.stderr[-8000:]).strip()
        raise BuildError(f"compiling model '{name}' failed (sources in {folder})", output)
    shutil.rmtree(tmp / "build", ignore_errors=True)


def import_extension(so_path, name: str):
    """Import a compiled ``_kernels`` extension from a file path under a unique name, checking
    that it is the model ``name`` it is taken for."""
    so_path = Path(so_path)
    modname = f"kanegen_cache_{so_path.parent.name.replace('-', '_').replace('.', '_')}._kernels"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, so_path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError as exc:
        raise BuildError(f"cannot import the compiled model {so_path}: {exc}; delete "
                         f"{so_path.parent} to rebuild it") from None
    found = getattr(module, "METADATA", {}).get("name")
    if found != name:
        raise BuildError(f"the extension {so_path} is model '{found}', not '{name}'; delete "
                         f"{so_path.parent} to rebuild it")
    sys.modules[modname] = module
    return module


def bundled_names() -> list:
    from .codegen.files import installed_generated_dirs
    return sorted(p.name for folder in installed_generated_dirs() for p in folder.iterdir()
                  if p.is_dir() and (p / "__init__.py").is_file())


def python_include() -> str:
    return sysconfig.get_paths()["include"]
