"""Sizes that scale with the canvas: one Style per figure."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Style:
    s: float                                 # 1.0 at 1600 x 1000

    @classmethod
    def for_size(cls, width: int, height: int) -> "Style":
        return cls(min(3.0, max(0.5, math.sqrt(width * height) / 1265.0)))

    def px(self, v: float) -> float:
        return v * self.s

    @property
    def font(self) -> int:                   # labels
        return max(9, round(13 * self.s))

    @property
    def small(self) -> int:                  # ticks, legends
        return max(8, round(11.5 * self.s))

    @property
    def header(self) -> int:                 # card titles
        return max(10, round(14.5 * self.s))

    @property
    def title(self) -> int:                  # the figure title
        return max(12, round(21 * self.s))

    @property
    def axis_left(self) -> float:            # room for y tick labels and the y title
        return self.small * 3.3 + self.font * 1.3 + self.px(6)

    @property
    def axis_bottom(self) -> float:          # room for x tick labels and the x title
        return self.small * 1.3 + self.font * 1.35 + self.px(8)

    @property
    def gap(self) -> float:
        return max(6.0, 14 * self.s)

    @property
    def thin(self) -> float:                 # family members
        return max(1.0, 1.3 * self.s)

    @property
    def bold(self) -> float:                 # the chosen member
        return max(2.0, 3.4 * self.s)
