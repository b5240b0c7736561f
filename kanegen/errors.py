"""Errors a user can act on.

Every error names where the problem is (file, body, key) and what was expected, so the CLI
can print it as one line instead of a traceback.
"""
from __future__ import annotations

import difflib


class KanegenError(Exception):
    """Base class of all errors kanegen raises on purpose (user-facing, one line)."""


class ModelError(KanegenError):
    """A model description is invalid.

    Parameters
    ----------
    message : what is wrong and what is expected.
    source : the model file (or ``"<python>"`` for the Python API).
    body : the body the problem is in, if any.
    key : the key the problem is in, if any.
    """

    def __init__(self, message: str, source: str | None = None, body: str | None = None,
                 key: str | None = None):
        self.source, self.body, self.key, self.reason = source, body, key, message
        where = []
        if source:
            where.append(printable(str(source)))
        if body:
            where.append(f"body '{body}'")
        if key:
            where.append(f"key '{key}'")
        super().__init__(f"{': '.join(where)}: {message}" if where else message)


class BuildError(KanegenError):
    """Compiling generated code failed; carries the compiler's own output."""

    def __init__(self, message: str, compiler_output: str = ""):
        self.compiler_output = compiler_output
        text = message
        if compiler_output:
            text += "\n--- compiler output ---\n" + compiler_output.strip()
        super().__init__(text)


class InputError(KanegenError):
    """A runtime argument (state, parameter, input) has the wrong name, shape or value."""


def printable(text: str) -> str:
    """``text`` as is when it is plain printable text, else its repr (a file name with a
    newline or a terminal escape in it stays on one line and shows what it is)."""
    return text if text.isprintable() else repr(text)


def did_you_mean(word: str, choices) -> str:
    """A ' (did you mean 'x'?)' suffix for an unknown name, or '' if nothing is close."""
    close = difflib.get_close_matches(word, sorted(choices), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""
