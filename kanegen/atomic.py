"""Writing a file so that no reader ever sees half of it: the text goes to a temporary file in
the same folder, which then replaces the target in one rename (atomic on POSIX and Windows
within one file system) -- a build cache shared by processes, a model file or a record that a
crash must not leave truncated."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomic(path, text: str, check=None) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file beside it; ``check``: a
    function of the temporary file's path run before the replace (a validation: when it
    raises, the temporary file is removed, ``path`` is untouched and the error propagates).
    Returns the path."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        if check is not None:
            check(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
