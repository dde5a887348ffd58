"""Numbers as users write them: a number, or a fraction string like "-2/3" (scenes, CLI)."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from .errors import DLACError


def parse_number(v, key, where):
    """v as a float; DLACError naming `key` and `where` otherwise."""
    if isinstance(v, bool):
        raise DLACError(f"{where}: '{key}' must be a number, got {v!r}")
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        try:
            return float(Fraction(v.strip()))
        except (ValueError, ZeroDivisionError):
            pass
    raise DLACError(f"{where}: '{key}' must be a number or a fraction like \"-2/3\", got {v!r}")


def json_safe(x):
    """x with its non-finite floats as None (JSON has no inf or NaN), numpy scalars as Python's."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, np.generic):
        return json_safe(x.item())
    return x
