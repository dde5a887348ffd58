"""Run a real viewer window's own loop (Viewer.run, by hand: ViewerState.live_map) with a design
map whose solve takes 0.4 s, press alpha on, and print what the frames drew (JSON).  Run by
test_viewer.py in a process of its own."""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SLOW = 0.4          # seconds a map's solve takes here


def main() -> None:
    from explorer.model.problem import G1Problem
    from explorer.viewer.state import ViewerState
    from explorer.viewer.window import Viewer
    pb = G1Problem(0.0, 0.0, math.radians(40), 1.0, 0.0, math.radians(50), -2 / 3, 24, "live map")
    st = ViewerState([pb], "numpy", map_resolution=10)
    solve = st._jobs._solve
    st._jobs._solve = lambda key: (time.sleep(SLOW), solve(key))[1]
    st.key("m")
    st.key("1")
    v = Viewer(st, "live map", (900, 600), ".")
    frames, t0 = [], time.monotonic()
    draw = v.frame

    def frame(move=None, swap=True):
        ms = draw(move, swap)
        d = st.design
        frames.append(dict(t=time.monotonic() - t0, ms=ms, edit=st.edit.alpha,
                           shown=None if d is None else d.alpha, behind=st.map_behind(),
                           status="under way" in st.status_line()))
        if len(frames) == 1:
            st.key("right")                     # a key while the first map is still solved
            v.dirty = True
        if d is not None and d.alpha == st.edit.alpha and st.edit.alpha != pb.alpha or time.monotonic() - t0 > 20:
            st.quit = True
        return ms

    v.frame = frame
    try:
        rc = v.run()
    finally:
        v.close()
    print(json.dumps(dict(rc=rc, frames=frames, live=st.map_wait is False, start=pb.alpha)))


if __name__ == "__main__":
    main()
