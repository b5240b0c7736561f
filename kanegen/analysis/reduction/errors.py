"""The one exception of model reduction: every module of the package raises it."""
from __future__ import annotations

from ...errors import InputError


class ReductionError(InputError):
    """A reduction cannot be carried out as asked (breakdown, unsupported system, bad
    options); one line naming what to change."""
