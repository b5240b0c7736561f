"""One entry point over the three reduction methods: ``METHODS`` and :func:`reduce`."""
from __future__ import annotations

from ..system import LinearSystem
from .continued_fraction import reduce_cf
from .errors import ReductionError
from .reduced import ReducedModel
from .transfer import TransferFunction
from .truncation import balanced_truncation, modal_truncation

METHODS = ("cf", "bt", "modal")


def reduce(tf: TransferFunction | LinearSystem, order, method="cf", **options) -> ReducedModel:
    """Reduce G to ``order`` by ``method`` (cf, bt, modal); options go to the method. ``tf``: a
    TransferFunction or a SISO LinearSystem with a second-order form (the methods convert it
    by :func:`~.transfer.as_transfer_function`)."""
    if method == "cf":
        return reduce_cf(tf, order, **options)
    if method == "bt":
        return balanced_truncation(tf, order)
    if method == "modal":
        return modal_truncation(tf, order, **options)
    raise ReductionError(f"unknown reduction method '{method}' (cf, bt, modal, all)")
