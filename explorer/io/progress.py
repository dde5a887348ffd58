"""Progress bars on stderr (tqdm), for work longer than about a second.

Shown only on a terminal and never with --quiet: in logs and pipes a bar is noise."""
from __future__ import annotations

import sys

from tqdm import tqdm


def is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """update(done) with done in [0, total] (absolute, not a step); close() ends the bar.
    enabled=False (--quiet) or a stream that is not a terminal: silent.  Nothing is drawn
    before `delay` seconds (short runs stay quiet)."""

    def __init__(self, total: float, label: str = "sweep", unit: str = "segments", stream=None,
                 enabled: bool = True, delay: float = 1.0, force: bool = False):
        stream = stream if stream is not None else sys.stderr
        shown = enabled and (force or is_terminal(stream))
        self.bar = tqdm(total=max(float(total), 1.0), desc=label, unit=unit, unit_scale=True, file=stream,
                        delay=delay, disable=not shown, dynamic_ncols=True, leave=True,
                        bar_format="{desc} {percentage:5.1f}% |{bar:30}| {n_fmt}/{total_fmt} {unit} "
                                   "[{elapsed}<{remaining}, {rate_fmt}]")

    def update(self, done: float) -> None:
        if not self.bar.disable:
            self.bar.update(min(float(done), self.bar.total) - self.bar.n)

    def close(self) -> None:
        self.bar.close()
