"""Progress of long work on stderr: each stage's name, then its time when it is done
(deriving, generating, compiling a model's parts), and a counter for repeated steps (fitting
candidate k of n). Off unless switched on: the command line switches it on when stderr is a
terminal (``--quiet`` off, ``--progress`` on even when not); in Python, :func:`enable` or
``KANEGEN_PROGRESS=1``. It never writes to stdout, which carries results (and JSON)."""
from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager

_STATE = {"on": None}


def enable(on: bool | None = True):
    """Switch the progress lines on (or off; None: as ``KANEGEN_PROGRESS`` says) for this
    process; returns the setting it replaces."""
    previous, _STATE["on"] = _STATE["on"], (None if on is None else bool(on))
    return previous


def enabled() -> bool:
    on = _STATE["on"]
    return os.environ.get("KANEGEN_PROGRESS", "") == "1" if on is None else on


@contextmanager
def stage(text: str):
    """``kanegen: <text> ...`` before a long stage, its duration (s) after it."""
    if not enabled():
        yield
        return
    print(f"kanegen: {text} ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    try:
        yield
    finally:
        print(f"kanegen: {text}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)


def step(k: int, n: int, text: str):
    """``kanegen: <text> (k of n)`` for the k-th of n repeated steps (1-based)."""
    if enabled():
        print(f"kanegen: {text} ({k} of {n})", file=sys.stderr, flush=True)
