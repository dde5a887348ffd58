"""Numbers as users write them: a number, or a fraction string like "-2/3" (scenes, CLI)."""
from __future__ import annotations

from fractions import Fraction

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
