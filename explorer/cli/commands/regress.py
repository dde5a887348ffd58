"""Render regression tests of your own scenes: render each scene offscreen and compare it with golden images.

For every scene (files, or folders of *.toml) and every render variant its [render] table
names, the render is compared with GOLDEN/<scene>[.variant].png: a pixel differs when a
channel differs by more than --threshold (0..255), and a render fails when more than
--tolerance of its pixels differ.  The numbers behind the picture (each family's n, delta or
beta, energy and choice) are compared with GOLDEN/<scene>.json to a relative --rtol, so that a
numeric regression is named even below the pixel tolerance.  Failures leave the new render, a
diff image (differing pixels red over a faded golden) and the new numbers under --output.
One line per scene; --json prints one JSON document instead.  --update writes the goldens
(atomically; unchanged files are left alone).  Exit status: 0 every scene passes, 1 a scene
regressed or a golden is missing, 2 bad input.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ...io.atomic import check_target
from ...model.errors import InputError, OutputError
from ...regress import RTOL, THRESHOLD, TOLERANCE


def _share(text: str) -> float:
    try:
        v = float(text.rstrip("%")) / (100.0 if text.endswith("%") else 1.0)
    except ValueError:
        raise InputError(f"--tolerance must be a share of pixels in [0, 1] (or a percentage like 0.5%), got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise InputError(f"--tolerance must be a share of pixels in [0, 1], got {text!r}")
    return v


def add_arguments(p):
    p.add_argument("scenes", nargs="+", metavar="SCENES", help="scene files or folders of *.toml")
    p.add_argument("--golden", required=True, metavar="DIR", help="folder of the golden PNGs and JSONs")
    p.add_argument("--update", action="store_true", help="write the goldens instead of comparing")
    p.add_argument("--tolerance", default=str(TOLERANCE), metavar="SHARE",
                   help=f"share of differing pixels allowed, 0..1 or a percentage (default {TOLERANCE})")
    p.add_argument("--threshold", type=int, default=THRESHOLD, metavar="LEVEL",
                   help=f"a pixel differs when a channel differs by more than LEVEL, 0..255 (default {THRESHOLD})")
    p.add_argument("--rtol", type=float, default=RTOL, metavar="R",
                   help=f"relative change of a golden number that counts as a regression (default {RTOL:g})")
    p.add_argument("-o", "--output", default="dlac-regress", metavar="DIR",
                   help="where failing renders, diffs and new numbers go (default ./dlac-regress)")
    p.add_argument("--report", metavar="REPORT.html", help="also write an HTML report (golden, new, diff side by side)")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of a line per scene")
    p.add_argument("--backend", default="numpy",
                   help="kernel backend of the solves (default numpy; the figure names it, so goldens depend on it)")


def run(args):
    from ...regress import Settings, run as regress
    from ...regress.report import write_report
    from ...figure import text
    tol = _share(args.tolerance)
    if not 0 <= args.threshold <= 255:
        raise InputError(f"--threshold must be 0..255, got {args.threshold}")
    if not args.rtol >= 0:
        raise InputError(f"--rtol must be >= 0, got {args.rtol}")
    golden = Path(args.golden)
    if golden.exists() and not golden.is_dir():
        raise InputError(f"--golden {golden}: not a folder")
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--output {out}: not a folder")
    if args.report:
        if not args.report.lower().endswith((".html", ".htm")):
            raise InputError(f"--report {args.report!r} must end with .html")
        check_target(args.report)
    from kernels import get_backend
    get_backend(args.backend)
    if not text.has_dejavu():
        print("dlac: note: DejaVu Sans is not installed (apt-get install fonts-dejavu-core): text is drawn "
              "in Pillow's default font, and goldens made with DejaVu will differ", file=sys.stderr)
    settings = Settings(golden=golden, out=out, tolerance=tol, threshold=args.threshold, rtol=args.rtol,
                        backend=args.backend)

    def line(r):
        if not args.json:
            print(r.message, flush=True)

    results = regress(args.scenes, settings, update=args.update, on_result=line)
    failed = sum(r.failed for r in results)
    if args.report:
        write_report(results, args.report)
    rc = 1 if failed else 0
    if args.json:
        print(json.dumps({"scenes": [r.to_dict() for r in results], "failed": failed, "exit": rc,
                          "golden": str(golden), "update": args.update, "tolerance": tol,
                          "threshold": args.threshold, "rtol": args.rtol, "backend": args.backend}))
    elif not args.update:
        passed = len(results) - failed
        print(f"dlac regress: {len(results)} scene{'s' if len(results) != 1 else ''}: {passed} passed, {failed} "
              f"failed" + (f"; see {out}/" if failed else "") + (f" and {args.report}" if failed and args.report else ""))
    return rc
