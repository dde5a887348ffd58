"""A progress bar on stderr for work longer than about a second (silent before that)."""
from __future__ import annotations

import sys
import time


class Progress:
    """update(done) with done in [0, total]; close() ends the line.  On a terminal the bar is
    redrawn in place; otherwise a line is printed at every further 10%."""

    def __init__(self, total: float, label: str = "sweep", unit: str = "segments", stream=None,
                 enabled: bool = True, delay: float = 1.0):
        self.total, self.label, self.unit = max(float(total), 1.0), label, unit
        self.stream = stream if stream is not None else sys.stderr
        self.enabled, self.delay = enabled, delay
        self.t0 = time.monotonic()
        self.drawn = False
        self.last_decile = -1
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def update(self, done: float) -> None:
        elapsed = time.monotonic() - self.t0
        if not self.enabled or (elapsed < self.delay and not self.drawn):
            return
        frac = min(max(done / self.total, 0.0), 1.0)
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else float("inf")
        text = (f"{self.label} {100 * frac:5.1f}% |{'#' * int(30 * frac):<30}| {done:.3g}/{self.total:.3g} "
                f"{self.unit}, {rate:.3g}/s, {elapsed:.1f} s" + (f", ETA {eta:.0f} s" if frac < 1 else ""))
        if self.tty:
            self.stream.write("\r" + text)
        else:
            decile = int(10 * frac)
            if decile == self.last_decile:
                return
            self.last_decile = decile
            self.stream.write(text + "\n")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn and self.tty:
            self.stream.write("\n")
            self.stream.flush()
