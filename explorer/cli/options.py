"""Options several subcommands share: the resource limits of a request (explorer.pipeline.limits)."""
from __future__ import annotations

import contextlib
import math
import re
import sys
from pathlib import Path, PurePath

from ..io.guard import refuse_inputs
from ..model.errors import DLACError, InputError

UNITS = {"": 1, "b": 1, "k": 1 << 10, "kb": 1000, "kib": 1 << 10, "m": 1 << 20, "mb": 10**6, "mib": 1 << 20,
         "g": 1 << 30, "gb": 10**9, "gib": 1 << 30, "t": 1 << 40, "tb": 10**12, "tib": 1 << 40}
SIZE_RE = re.compile(r"^\s*([0-9.eE+]+)\s*([a-zA-Z]*)\s*$")


def parse_bytes(text: str, flag: str = "--max-memory") -> float:
    """'8G', '512MiB', '2e9' -> bytes (K, M, G, T binary; KB, MB, GB, TB decimal)."""
    m = SIZE_RE.match(text or "")
    unit = m.group(2).lower() if m else ""
    try:
        v = float(m.group(1)) * UNITS[unit] if m else math.nan
    except (ValueError, KeyError):
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{flag} must be a positive size like 8G, 512M or 2e9 (bytes), got {text!r}")
    return v


def parse_count(text: str, flag: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v >= 1):
        raise InputError(f"{flag} must be a number >= 1 like 1e12, got {text!r}")
    return v


def add_limit_arguments(p, scene: bool = True, solve: bool = True) -> None:
    """--max-problems (scenes), --max-memory and --max-work (solves)."""
    if scene:
        p.add_argument("--max-problems", metavar="P", default=None,
                       help="the most problems (and raw-grid delta values) a scene may expand to (default 1e7)")
    if solve:
        p.add_argument("--max-memory", metavar="SIZE", default=None,
                       help="the most memory a request may need, estimated before solving, e.g. 8G "
                            "(default: half of this machine's)")
        p.add_argument("--max-work", metavar="W", default=None,
                       help="the most term evaluations of (80)/(72) a request may take, estimated before "
                            "solving (default 1e12: hours on numpy)")


def max_problems(args) -> int:
    from ..io.scene import MAX_PROBLEMS
    text = getattr(args, "max_problems", None)
    return MAX_PROBLEMS if text is None else int(parse_count(text, "--max-problems"))


def limits_from_args(args):
    """explorer.pipeline.limits.Limits with --max-memory / --max-work."""
    from ..pipeline.limits import Limits
    mem, work = getattr(args, "max_memory", None), getattr(args, "max_work", None)
    return Limits(max_memory=None if mem is None else parse_bytes(mem),
                  max_work=None if work is None else parse_count(work, "--max-work"))


def load_scene(args, path=None):
    """The scene of args.scene (or path) within --max-problems."""
    from ..io.scene import load_scene as load
    mem = getattr(args, "max_memory", None)
    return load(path if path is not None else args.scene, max_problems(args),
                None if mem is None else parse_bytes(mem))


def scene_include_rejected(scene) -> bool:
    """A scene's [candidates] include_rejected (checked by explorer.io.scene): its members
    outside Lemma 7.1's range (85) solved and drawn, flagged (as --include-rejected / --all-n)."""
    return False if scene is None else bool(scene.candidates.get("include_rejected", False))


def output_format(path: str | None, formats: dict, flag: str = "-o/--output", default: str | None = None) -> str | None:
    """The format of an output file by its suffix (formats: '.suffix' -> format name): an
    unknown suffix is an error naming the known ones (never a file in another format under that
    name); no suffix: `default` (None: an error too).  path None: None."""
    if path is None:
        return None
    suffix = PurePath(path).suffix.lower()
    if suffix in formats:
        return formats[suffix]
    known = ", ".join(formats)
    if not suffix and default is not None:
        return default
    what = f"unknown suffix {suffix!r}" if suffix else "no suffix"
    raise InputError(f"{flag} {path}: {what}; the format follows the suffix: {known}")


def add_output_arguments(p) -> None:
    """--wait: a second writer of the same output waits for the first (default: refused)."""
    p.add_argument("--wait", action="store_true",
                   help="if another dlac run is writing the same output, wait for it to finish (default: refuse)")


def scene_file(args):
    """The file args.scene names (a path or a built-in scene), None where it names none (the
    scene's loading reports that)."""
    from ..io.builtin import resolve_scene    # importlib.resources: not at `dlac --help`
    arg = getattr(args, "scene", None)
    if not arg:
        return None
    try:
        return resolve_scene(arg)
    except (DLACError, OSError, ValueError):
        return None


@contextlib.contextmanager
def guarded_outputs(args, outputs, folders=()):
    """Refuse an output that is the scene the command reads (explorer.io.guard), then hold the
    lock of every output (explorer.io.lock) for the block: a second writer gets one line naming
    this run, or waits with --wait.  Outputs whose folder does not exist yet (solve --render
    creates it) are checked but not locked; folders: (output folder, regex of the names written
    in it), locked as one output."""
    from ..io.lock import output_locks        # dataclasses, filelock: not at `dlac --help`
    outputs = [o for o in outputs if o is not None]
    refuse_inputs(outputs, [scene_file(args)], folders)
    lockable = [o for o in list(outputs) + [f for f, _ in folders] if Path(o).parent.is_dir() or not str(Path(o).parent)]
    with output_locks(lockable, wait=getattr(args, "wait", False)) as held:
        for pid in held.stale:
            print(f"dlac: note: took over a lock whose holder (pid {pid}) ended without releasing it",
                  file=sys.stderr)
        yield held
