"""Stage 4: build — compile a generated model folder into importable extensions.

A model is two plain C extensions, ``_kernels`` (the real kernels and integrators) and
``_kernels_cs`` (the complex-step copy for exact derivatives), each a table of entry points
that the one generic wrapper ``kanegen.kernel_wrapper`` (compiled once with kanegen) calls: no
Cython per model. Bundled models in the repo's ``generated/`` are compiled by ``pip install .``
(setup.py) and import as ``kanegen.generated.<name>``. A user's own model is compiled on demand
by one compiler call per part into a cache folder keyed by the sha256 of its C sources and
kanegen's headers (``$KANEGEN_CACHE`` or ``~/.cache/kanegen``), the complex part only when a
derivative is first asked for; a changed model never reuses a stale build and an unchanged
one is not rebuilt. Compiler failures raise :class:`BuildError` carrying the compiler's own
output.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import json
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from filelock import FileLock

from .atomic import write_atomic
from .errors import BuildError, ModelError
from .progress import stage
from .version import __version__

# No -ffast-math: it changes results (a trap Pinocchio users hit).
WARNING_ARGS = ["-Wno-unused-variable", "-Wno-unused-function", "-Wno-unused-but-set-variable"]
EXTRA_COMPILE_ARGS = ["-O2"] + WARNING_ARGS
OPT_LEVELS = ("-O0", "-O1", "-O2", "-O3", "-Os")


def compile_args(part="real") -> list:
    """The C compiler flags of on-demand builds: -O2, or the level in ``$KANEGEN_OPT``
    (-O0 .. -O3, -Os). The test suite builds at -O0 (gcc several times faster; without
    -ffast-math and FMA contraction the numbers are the same); the level is part of the
    cache key. The complex-step copy (``part="complex"``) is compiled at -O1 at most: its
    Jacobians and linear matrices run as fast as at -O2 (human13: 32 ms and 3.8 ms either
    way, benchmarks/bench_generation.py) for 40 % of the compile time."""
    level = os.environ.get("KANEGEN_OPT", "").strip() or "-O2"
    if level not in OPT_LEVELS:
        raise BuildError(f"KANEGEN_OPT must be one of {', '.join(OPT_LEVELS)}, got {level!r}")
    if part == "complex" and level != "-O0":
        level = "-O1"
    return [level] + WARNING_ARGS


def cache_root() -> Path:
    """The build cache: ``$KANEGEN_CACHE`` (an empty value counts as unset) or
    ``~/.cache/kanegen``, as an absolute path (the compiler runs in the build folder: a
    relative cache path sent it looking for the source below itself)."""
    value = os.environ.get("KANEGEN_CACHE", "").strip()
    return (Path(value).expanduser() if value else Path.home() / ".cache" / "kanegen").absolute()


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


def cached_model_file(text: str, name: str) -> Path:
    """A model file's text written into the build cache (``models/<name>-<hash>.toml``), named
    by its content's hash: written once, then found again, never a file of the user's (a
    Python-built model, a bundled model's variant); from there it is generated and compiled
    into the cache like any user's model file."""
    folder = _writable_cache() / "models"
    folder.mkdir(exist_ok=True)
    path = folder / f"{name}-{hashlib.sha256(text.encode()).hexdigest()[:16]}.toml"
    if not path.is_file():
        write_atomic(path, text)
    return path


def extension_suffix() -> str:
    return importlib.machinery.EXTENSION_SUFFIXES[0]


MANIFEST = "kg_build.json"
PARTS = {"real": "_kernels", "complex": "_kernels_cs"}   # part -> extension module name
_PART_SOURCE = {"real": "{name}.c", "complex": "{name}_cs.c"}


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _manifest(target: Path) -> dict:
    try:
        data = json.loads((target / MANIFEST).read_text())
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _part_ok(target: Path, so: Path, key: str) -> bool:
    """A built part is whole when the entry's manifest names this key and the extension's
    bytes still hash to what was recorded when it was built."""
    manifest = _manifest(target)
    return (manifest.get("key") == key and so.is_file()
            and _file_sha256(so) == manifest.get("extensions", {}).get(so.name))


def build_key(folder, name=None) -> str:
    """The cache key of a model folder: its sources hash (C sources and kanegen's headers) and
    the optimisation level."""
    from .codegen.files import code_hash
    key = code_hash(folder, name)
    args = compile_args()
    if args != EXTRA_COMPILE_ARGS:    # another optimisation level is another build
        key = hashlib.sha256((key + " ".join(args)).encode()).hexdigest()
    return key


def build_folder(folder, part="real", name=None) -> Path:
    """Compile one part of a generated model folder into the build cache and return the path
    of its extension: ``"real"`` (``_kernels``, the kernels and integrators) or ``"complex"``
    (``_kernels_cs``, the complex-step copy for exact derivatives, asked for separately so a
    model that is only simulated never pays for it). ``name``: the model's name, when the
    folder is not named after it (a cache entry). Keyed by :func:`build_key`: a changed model
    never reuses a stale build, an unchanged one is not rebuilt.

    Safe under concurrency and interruption: one lock per cache key (a second process waits
    and reuses the first one's build); each part is compiled in a temporary folder, the first
    one published with the sources by an atomic rename of that folder, a later one by an
    atomic rename of its file; and an extension that no longer matches the hash recorded at
    build time (truncated, damaged, replaced) is rebuilt.
    """
    from .codegen.files import code_file_names, is_model_folder
    folder = Path(folder)
    if part not in PARTS:
        raise ValueError(f"part must be one of {', '.join(PARTS)}, got {part!r}")
    name = name or folder.name
    if not is_model_folder(folder, name):
        raise ModelError("not a generated model folder (expected <model>.h, <model>.c, "
                         "<model>_cs.c and metadata.json; regenerate it with kanegen generate)",
                         str(folder))
    key = build_key(folder, name)
    target = cache_root() / f"{name}-{key[:20]}"
    so = target / f"{PARTS[part]}{extension_suffix()}"
    if _part_ok(target, so, key):
        return so
    root = _writable_cache()
    with FileLock(str(root / f".{target.name}.lock")):
        if _part_ok(target, so, key):        # built by another process while we waited
            return so
        for orphan in root.glob(f".{target.name}.tmp*"):   # left by a killed build
            shutil.rmtree(orphan, ignore_errors=True)
        manifest = _manifest(target)
        if manifest.get("key") != key:       # a damaged or half-written entry
            shutil.rmtree(target, ignore_errors=True)
            manifest = {"model": name, "key": key, "kanegen_version": __version__,
                        "python": sys.version.split()[0], "extensions": {}}
        sources = target if target.is_dir() else folder
        tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".{target.name}.tmp"))
        try:
            for fname in code_file_names(name) + ("metadata.json",):
                shutil.copy2(sources / fname, tmp / fname)
            with stage(f"compiling {name} ({part} kernels)"):
                _compile(tmp / _PART_SOURCE[part].format(name=name), tmp / so.name, name, part)
            manifest.setdefault("extensions", {})[so.name] = _file_sha256(tmp / so.name)
            if target.is_dir():              # a second part joins a published entry
                (tmp / so.name).replace(so)
                _write_manifest(target, manifest)
            else:                            # the first part publishes the entry
                _write_manifest(tmp, manifest)
                tmp.rename(target)
        finally:   # Ctrl-C included: leave no half-written entry behind
            shutil.rmtree(tmp, ignore_errors=True)
    return so


def _write_manifest(target: Path, manifest: dict):
    write_atomic(target / MANIFEST, json.dumps(manifest, indent=1))


def compiler_command(source: Path, out: Path, part="real") -> list:
    """The one compiler call that turns a model's C source into an extension: the compiler
    and linker Python was built with (sysconfig LDSHARED), position-independent, the
    optimisation level of :func:`compile_args`, Python's and kanegen's headers. No
    -ffast-math; no strict aliasing (the complex entry points read double complex arrays as
    interleaved doubles)."""
    ldshared = sysconfig.get_config_var("LDSHARED") or "cc -shared"
    ccshared = sysconfig.get_config_var("CCSHARED") or "-fPIC"
    from .codegen.printer import template_dir
    return (shlex.split(ldshared) + shlex.split(ccshared) + compile_args(part)
            + ["-DNDEBUG", "-fwrapv", "-fno-strict-aliasing", "-I", str(source.parent),
               "-I", str(template_dir()), "-I", python_include(), str(source), "-o", str(out)])


def _compile(source: Path, out: Path, name: str, part="real"):
    cmd = compiler_command(source, out, part)
    try:
        proc = subprocess.run(cmd, cwd=source.parent, capture_output=True, text=True)
    except OSError as exc:
        raise BuildError(f"compiling model '{name}' failed: cannot run the C compiler "
                         f"{cmd[0]!r} ({exc.strerror or exc}); install a C compiler (gcc or "
                         "clang)") from None
    if proc.returncode != 0 or not out.is_file():
        output = (proc.stdout[-4000:] + "\n" + proc.stderr[-8000:]).strip()
        raise BuildError(f"compiling model '{name}' failed ({source.name})", output)


def import_extension(so_path, name: str):
    """Import a compiled model extension (``_kernels`` or ``_kernels_cs``) from a file path
    under a unique name, checking that it is the model ``name`` it is taken for."""
    so_path = Path(so_path)
    stem = so_path.name.split(".")[0]
    modname = f"kanegen_cache_{so_path.parent.name.replace('-', '_').replace('.', '_')}.{stem}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, so_path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError as exc:
        raise BuildError(f"cannot import the compiled model {so_path}: {exc}; delete "
                         f"{so_path.parent} to rebuild it") from None
    found = getattr(module, "MODEL", None)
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
