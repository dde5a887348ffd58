"""The design map's S routes side by side in one process (docs/design_map.md, DLAC_MAP_ROUTE):
family (s_family.cl on OpenCL GPUs) and rows (s_solve + s_cells_of_rows on the device), alternating,
map_frame_time at 256^2 (the viewer's path).  Usage: xvfb-run -a python scripts/map_routes.py BACKEND [RES]."""
import sys
import numpy as np
from kernels import get_backend
from explorer.viewer.interactive import map_frame_time
name, res = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 256
be = get_backend(name)
for route in ("family", "rows", "family", "rows"):
    be.cells_on_device = route == "rows"
    st = {}
    t = map_frame_time(name, res, repeats=4, stats=st)
    print(f"{name} {route}: frames ms {np.round(1e3 * t, 1).tolist()} solve {np.round(1e3 * st['solve'], 1).tolist()}", flush=True)
