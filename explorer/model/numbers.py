"""Numbers as users write them: a number, or a fraction string like "-2/3" (scenes, CLI).

The one parser of every scene value and numeric flag.  A value is checked before anything is
made of it: booleans are not numbers; integers of any size and strings of any length are
accepted as input but must fit (a float within float64's range, an integer within the key's
limits); non-finite values are refused unless asked for; strings longer than MAX_TEXT are
refused unread.  Error messages name the key (and the file / entry in `where`) and quote at
most QUOTE characters of the offending value (quote).
"""
from __future__ import annotations

import math
import re
from fractions import Fraction

import numpy as np

from .errors import InputError, LimitError

QUOTE = 80                  # characters of an offending value an error message shows
MAX_TEXT = 1000             # the longest number string (or scene text) read
MAX_EXPONENT = 4000         # |e| of a decimal exponent: beyond, no float64 but 0 or overflow
_EXP_RE = re.compile(r"[eE]\s*([+-]?\d+)")


def quote(v, limit: int = QUOTE) -> str:
    """repr(v), cut to about `limit` characters ('...' and the full length added)."""
    if isinstance(v, str) and len(v) > 4 * limit:
        v = v[: 4 * limit]                           # repr of a huge string: not all of it
        cut = True
    else:
        cut = False
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 4 * limit:
        digits = v.bit_length() * 0.30103
        return f"an integer of about {digits:,.0f} digits"
    try:
        r = repr(v)
    except ValueError:                              # an int beyond sys.get_int_max_str_digits
        return f"an integer of about {v.bit_length() * 0.30103:,.0f} digits"
    if len(r) > limit or cut:
        return r[: limit - 3] + "..."
    return r


def _label(key, where) -> str:
    """'--alpha' for a flag (where None or ''), "FILE: problem 1: 'alpha'" for a scene key."""
    return f"{where}: '{key}'" if where else str(key)


def length_note(v) -> str:
    return f" ({len(v):,} characters)" if isinstance(v, str) and len(v) > QUOTE else ""


def parse_number(v, key, where=None, *, finite: bool = True, lo: float | None = None,
                 hi: float | None = None, positive: bool = False):
    """v (an int, a float, or a number / fraction string like "-2/3") as a float within float64's
    range; finite unless finite=False; within [lo, hi] where given; > 0 with positive.  A
    DLACError naming `key` and `where` otherwise."""
    name = _label(key, where)
    if isinstance(v, bool):
        raise InputError(f"{name} must be a number, got {v!r}")
    if isinstance(v, int):
        try:
            x = float(v)
        except OverflowError:
            raise InputError(f"{name} = {quote(v)} is beyond the float64 range (about +-1.8e308)") from None
    elif isinstance(v, float):
        x = v
    elif isinstance(v, np.generic) and isinstance(v.item(), (int, float)) and not isinstance(v.item(), bool):
        return parse_number(v.item(), key, where, finite=finite, lo=lo, hi=hi, positive=positive)
    elif isinstance(v, str):
        x = _parse_text(v, name)
    else:
        raise InputError(f"{name} must be a number or a fraction like \"-2/3\", got {quote(v)}")
    if finite and not math.isfinite(x):
        raise InputError(f"{name} must be a finite number, got {x!r}")
    if positive and not x > 0:
        raise InputError(f"{name} must be > 0, got {x!r}")
    if lo is not None and not x >= lo or hi is not None and not x <= hi:
        rng = f"between {lo:g} and {hi:g}" if lo is not None and hi is not None else (
            f">= {lo:g}" if lo is not None else f"<= {hi:g}")
        raise InputError(f"{name} must be {rng}, got {x!r}")
    return x


def _parse_text(v: str, name: str) -> float:
    s = v.strip()
    bad = f"{name} must be a number or a fraction like \"-2/3\", got {quote(v)}{length_note(v)}"
    if len(s) > MAX_TEXT:
        raise LimitError(f"{name} must be a number or a fraction like \"-2/3\" of at most {MAX_TEXT} "
                         f"characters, got a string of {len(v):,}: {quote(v, 40)}")
    if s.lower().lstrip("+-") in ("inf", "infinity", "nan"):
        return float(s)
    if any(abs(int(e)) > MAX_EXPONENT for e in _EXP_RE.findall(s)):
        raise InputError(f"{name} = {quote(v)} is beyond the float64 range (about +-1.8e308)")
    try:
        f = Fraction(s)
    except (ValueError, ZeroDivisionError):
        try:
            f = Fraction(*(Fraction(p.strip()) for p in s.split("/"))) if s.count("/") == 1 else None
        except (ValueError, ZeroDivisionError, TypeError):
            f = None
        if f is None:
            raise InputError(bad) from None
    try:
        return float(f)
    except OverflowError:
        raise InputError(f"{name} = {quote(v)} is beyond the float64 range (about +-1.8e308)") from None


def parse_integer(v, key, where=None, *, lo: int | None = None, hi: int | None = None,
                  lo_note: str = "", hi_note: str = "") -> int:
    """v as an int: an integer of any size, a float of integral value (39.0), or (a flag) its
    text; within [lo, hi] where given (the messages name the limit, with lo_note / hi_note)."""
    name = _label(key, where)
    x = v
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, str):
        s = x.strip()
        if len(s) > MAX_TEXT:
            raise LimitError(f"{name} must be an integer of at most {MAX_TEXT} characters, "
                             f"got a string of {len(x):,}: {quote(x, 40)}")
        if re.fullmatch(r"[+-]?\d+", s):
            x = int(s)                               # MAX_TEXT digits: within int()'s limit
        else:
            try:
                x = float(s)
            except ValueError:
                raise InputError(f"{name} must be an integer, got {quote(v)}") from None
    if isinstance(x, float) and x.is_integer():
        x = int(x)
    if isinstance(x, bool) or not isinstance(x, int):
        raise InputError(f"{name} must be an integer, got {quote(v)}")
    if lo is not None and x < lo:
        raise InputError(f"{name} must be an integer >= {lo}{lo_note}, got {quote(x)}")
    if hi is not None and x > hi:
        raise LimitError(f"{name} must be at most {hi}{hi_note}, got {quote(x)}")
    return x


def check_text(v, key, where=None, limit: int = MAX_TEXT) -> str:
    """v as a string of at most `limit` characters (titles, names)."""
    name = _label(key, where)
    if not isinstance(v, str):
        raise InputError(f"{name} must be a string, got {quote(v)}")
    if len(v) > limit:
        raise LimitError(f"{name} must be at most {limit:,} characters, got {len(v):,}: {quote(v, 40)}")
    return v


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
