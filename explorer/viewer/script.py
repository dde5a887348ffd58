"""`dlac view --script`: comma-separated events the window plays through its own input path
once it has drawn its first frame (for tests and CI under Xvfb).

    3, right, tab, c, m, ctrl+z           keys, by their names (explorer.viewer.state.KEYS)
    drag:theta1:30                        drag the end tangent's handle until it points at 30 deg
    drag:theta0:75:shift                  the start tangent, snapping (shift held)
    drag:end:1.2:0.1                      drag the end point to the world point (1.2, 0.1)
    drag:start:-0.1:0:steps=40            in 40 mouse moves (default 20), each a re-solved frame
    click:design:40:-15                   click the design map's cell nearest theta0 = 40, theta1 = -15
                                          (the map shows after `m`): load that problem
    hover:design:40:-15                   move the mouse over that cell: the status line (and the
                                          summary's map_hover) shows its numbers
"""
from __future__ import annotations

from dataclasses import dataclass

from ..model.errors import InputError
from ..figure.curve_panel import HANDLES
from .state import KEYS

DRAG_STEPS = 20
MAX_STEPS = 10000


@dataclass(frozen=True)
class Event:
    kind: str                   # "key", "drag", "click" or "hover"
    name: str                   # the key, the handle, or "design"
    values: tuple = ()          # drag: (x, y) for start / end, (degrees,) for theta0 / theta1; click: (t0, t1)
    shift: bool = False
    steps: int = DRAG_STEPS


def _number(text: str, token: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"--script: {token!r}: {text!r} is not a number") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise InputError(f"--script: {token!r}: {text!r} is not a finite number")
    return v


def parse_event(token: str) -> Event:
    token = token.strip()
    if token in KEYS:
        return Event("key", token)
    parts = token.split(":")
    kind = parts[0]
    if kind not in ("drag", "click", "hover") or len(parts) < 2:
        raise InputError(f"--script: unknown key {token!r}; known: {', '.join(sorted(KEYS))}, or drag:HANDLE:..., "
                         "click:design:THETA0:THETA1, hover:design:THETA0:THETA1")
    name, rest = parts[1], parts[2:]
    shift, steps, values = False, DRAG_STEPS, []
    for p in rest:
        if p == "shift":
            shift = True
        elif p.startswith("steps="):
            s = p[6:]
            if not s.isdigit() or not 1 <= int(s) <= MAX_STEPS:
                raise InputError(f"--script: {token!r}: steps must be an integer 1..{MAX_STEPS}, got {s!r}")
            steps = int(s)
        else:
            values.append(_number(p, token))
    if kind in ("click", "hover"):
        if name != "design" or len(values) != 2:
            raise InputError(f"--script: {token!r}: write {kind}:design:THETA0:THETA1 (degrees)")
        return Event(kind, name, tuple(values))
    if name not in HANDLES:
        raise InputError(f"--script: {token!r}: unknown handle {name!r}; known: {', '.join(HANDLES)}")
    want = 2 if name in ("start", "end") else 1
    if len(values) != want:
        what = "X:Y (world)" if want == 2 else "DEGREES"
        raise InputError(f"--script: {token!r}: write drag:{name}:{what}[:shift][:steps=K]")
    return Event("drag", name, tuple(values), shift, steps)


def parse_script(text: str) -> list[Event]:
    return [parse_event(t) for t in (text or "").split(",") if t.strip()]
