"""The live viewer's state, apart from any window: the G1 data being edited, the family solved
on the selected backend, the picked member, panel toggles, zoom and pan.  Keys arrive as names
("left", "tab", "m", ...) so that tests and --script drive exactly what the window does."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..model.errors import DLACError
from ..model.problem import G1Problem
from .curve_panel import feasible
from .figure import FigureOptions
from .layout import fmt, fmt_alpha

PARAMS = ("alpha", "theta0", "theta1", "N")
STEP = {"alpha": 0.02, "theta0": 0.5, "theta1": 0.5, "N": 1}
LABEL = {"alpha": "\u03b1", "theta0": "\u03b8\u2080", "theta1": "\u03b8\u2081", "N": "N"}
HELP = ("1 \u03b1 \u00b7 2 \u03b8\u2080 \u00b7 3 \u03b8\u2081 \u00b7 4 N: choose \u00b7 \u2190/\u2192 or right-drag: change "
        "(shift \u00d710) \u00b7 Tab: next solution \u00b7 click: pick curve \u00b7 drag: pan \u00b7 wheel, +/\u2212: zoom \u00b7 "
        "r: reset \u00b7 m: map \u00b7 c: comb \u00b7 PgUp/PgDn: problem \u00b7 s: save PNG \u00b7 h: help \u00b7 q: quit")
KEYS = {"1", "2", "3", "4", "left", "right", "up", "down", "shift+left", "shift+right", "tab",
        "shift+tab", "m", "c", "r", "h", "plus", "minus", "page_up", "page_down", "s", "q", "escape"}


@dataclass
class Edit:
    alpha: float
    theta0: float          # degrees
    theta1: float          # degrees
    N: int
    start: tuple
    end: tuple
    name: str


class ViewerState:
    def __init__(self, problems: list[G1Problem], backend: str = "numpy", index: int = 0, solve=None):
        from ..pipeline.solve import solve_problems
        self.problems, self.backend = problems, backend
        self._solve = solve or (lambda pb: solve_problems([pb], backend=backend)[0])
        self.active = "theta1"
        self.show_map = self.show_comb = False
        self.show_help = True
        self.message = ""
        self.family = None
        self.solve_ms = 0.0
        self.quit = False
        self.save_requested = False
        self.load(index)

    # --- data --------------------------------------------------------------------------------
    def load(self, index: int):
        self.index = index % len(self.problems)
        pb = self.problems[self.index]
        self.edit = Edit(pb.alpha, round(math.degrees(pb.theta0), 9), round(math.degrees(pb.theta1), 9),
                         pb.N, (pb.x0, pb.y0), (pb.x1, pb.y1), pb.name)
        self.original = (self.edit.alpha, self.edit.theta0, self.edit.theta1, self.edit.N)
        self.pick = None
        self.reset_view()
        self.resolve()

    def problem(self) -> G1Problem:
        e = self.edit
        name = e.name or f"problem {self.index + 1}"
        if (e.alpha, e.theta0, e.theta1, e.N) != self.original:
            name += " (edited)"
        return G1Problem(e.start[0], e.start[1], math.radians(e.theta0), e.end[0], e.end[1],
                         math.radians(e.theta1), e.alpha, int(e.N), name)

    def resolve(self):
        """Solve the edited problem on the backend; bad data keeps the last family, says why."""
        t = time.perf_counter()
        try:
            fam = self._solve(self.problem())
        except DLACError as e:
            self.message = str(e)
            return False
        self.solve_ms = 1e3 * (time.perf_counter() - t)
        self.family, self.message = fam, ""
        if self.pick is not None and self.pick not in feasible(fam):
            self.pick = None
        return True

    def change(self, param: str, steps: int) -> bool:
        e = self.edit
        if param == "N":
            e.N = int(min(400, max(2, e.N + steps)))
        elif param == "alpha":
            a = round(e.alpha + steps * STEP["alpha"], 10)
            if abs(a - 1.0) < 1e-9:                     # alpha = 1 is excluded (a = 0)
                a = round(a + math.copysign(STEP["alpha"], steps), 10)
            e.alpha = a
        else:
            setattr(e, param, round(getattr(e, param) + steps * STEP[param], 10))
        self.pick = None
        return self.resolve()

    # --- input ---------------------------------------------------------------------------------
    def key(self, name: str):
        if name not in KEYS:
            raise DLACError(f"unknown key {name!r}; known: {', '.join(sorted(KEYS))}")
        if name in ("1", "2", "3", "4"):
            self.active = PARAMS[int(name) - 1]
        elif name in ("left", "right", "down", "up", "shift+left", "shift+right"):
            sign = 1 if name.endswith(("right", "up")) else -1
            self.change(self.active, sign * (10 if name.startswith("shift") else 1))
        elif name in ("tab", "shift+tab"):
            self.cycle_pick(-1 if name == "shift+tab" else 1)
        elif name == "m":
            self.show_map = not self.show_map
        elif name == "c":
            self.show_comb = not self.show_comb
        elif name == "h":
            self.show_help = not self.show_help
        elif name == "r":
            self.reset_view()
        elif name in ("plus", "minus"):
            self.zoom *= 1.25 if name == "plus" else 0.8
        elif name in ("page_up", "page_down"):
            self.load(self.index + (1 if name == "page_down" else -1))
        elif name == "s":
            self.save_requested = True
        elif name in ("q", "escape"):
            self.quit = True

    def cycle_pick(self, d: int):
        ok = feasible(self.family) if self.family else []
        if not ok:
            return
        cur = self.pick if self.pick is not None else self.family.choice
        i = ok.index(cur) if cur in ok else -d
        self.pick = ok[(i + d) % len(ok)]

    def pick_at(self, x: float, y: float, panel, radius: float = 10.0) -> bool:
        """Pick the member whose polyline passes nearest (x, y) pixels, within radius."""
        import numpy as np
        best, best_d = None, radius
        for i, px in panel.members:
            a, b = px[:-1], px[1:]
            ab = b - a
            L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
            t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / L2, 0, 1)
            d = np.hypot(a[:, 0] + t * ab[:, 0] - x, a[:, 1] + t * ab[:, 1] - y).min()
            if d < best_d:
                best, best_d = i, d
        if best is not None:
            self.pick = best
        return best is not None

    def reset_view(self):
        self.zoom, self.pan = 1.0, (0.0, 0.0)

    def zoom_at(self, factor: float, x: float, y: float, panel):
        """Zoom about the pixel (x, y): the world point under it stays put."""
        wx, wy = panel.view.to_world(x, y)
        v = panel.view
        new_scale = v.scale * factor
        cx = wx - (x - v.px) / new_scale
        cy = wy + (y - v.py) / new_scale
        self.zoom *= factor
        self.pan = (self.pan[0] + cx - v.cx, self.pan[1] + cy - v.cy)

    def pan_by(self, dx: float, dy: float, panel):
        s = panel.view.scale
        self.pan = (self.pan[0] - dx / s, self.pan[1] + dy / s)

    # --- figure --------------------------------------------------------------------------------
    def status_line(self) -> str:
        e = self.edit
        vals = {"alpha": fmt_alpha(e.alpha), "theta0": fmt(e.theta0, 4) + "\u00b0",
                "theta1": fmt(e.theta1, 4) + "\u00b0", "N": str(e.N)}
        parts = [("\u25b8 " if p == self.active else "") + f"{LABEL[p]} = {vals[p]}" for p in PARAMS]
        fam = self.family
        n_ok = len(feasible(fam)) if fam else 0
        pick = self.pick if self.pick is not None else (fam.choice if fam else None)
        what = ""
        if fam is not None and pick is not None:
            s = fam.solutions[pick]
            what = (f"n = {s.n}, \u03b4 = {fmt(s.delta, 4)}" if s.shape == "S" else f"\u03b2 = {fmt(s.beta, 4)}") + \
                f", E = {fmt(s.energy, 5)}" + (" (min E)" if pick == fam.choice else " (picked)")
        line = (f"problem {self.index + 1}/{len(self.problems)} \u00b7 " + "   ".join(parts) +
                f" \u00b7 {n_ok} feasible" + (f" \u00b7 {what}" if what else "") +
                f" \u00b7 {self.backend} {self.solve_ms:.0f} ms")
        return line + (f" \u00b7 {self.message}" if self.message else "")

    def options(self) -> FigureOptions:
        return FigureOptions(map=self.show_map, comb=self.show_comb, backend=self.backend,
                             max_panels=1, highlight={0: self.pick} if self.pick is not None else {},
                             zoom={0: self.zoom}, pan={0: self.pan},
                             help_line=HELP if self.show_help else "", status_line=self.status_line())

    def summary(self) -> dict:
        fam = self.family
        return {"problem": self.index, "alpha": self.edit.alpha, "theta0": self.edit.theta0,
                "theta1": self.edit.theta1, "N": self.edit.N, "active": self.active,
                "feasible": len(feasible(fam)) if fam else 0,
                "choice": fam.choice if fam else None, "pick": self.pick,
                "map": self.show_map, "comb": self.show_comb, "zoom": self.zoom, "message": self.message}
