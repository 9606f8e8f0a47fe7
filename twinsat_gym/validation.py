"""Argument checks shared by every layer: a bad value raises ``ValueError`` naming the parameter,
its value and the allowed range (numpy only)."""

from __future__ import annotations

import math

import numpy as np


def check_real(name: str, value, lo=None, hi=None, lo_open: bool = True, hi_open: bool = True) -> float:
    """``value`` as a finite float inside the range, or ``ValueError`` naming it.

    ``lo``/``hi`` are the bounds (None: unbounded), ``lo_open``/``hi_open`` whether each excludes
    its bound. Booleans are refused (``True`` is not a number of tethers).
    """
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    bad = not math.isfinite(x)
    if lo is not None and (x <= lo if lo_open else x < lo):
        bad = True
    if hi is not None and (x >= hi if hi_open else x > hi):
        bad = True
    if bad:
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        rng = f"{'(' if lo_open or lo is None else '['}{lo_s}, {hi_s}{')' if hi_open or hi is None else ']'}"
        shown = value.item() if isinstance(value, np.generic) else value
        raise ValueError(f"{name}={shown!r} is outside the allowed range {rng}")
    return x
