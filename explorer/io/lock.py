"""One writer per output: an advisory lock file `.NAME.lock` beside each output (filelock's
flock on Unix), held for the whole run.

    with output_locks([out, candidates], wait=False) as held:
        ...                                   # held.stale: pids of ended holders taken over

A second writer of the same output gets a one-line DLACError naming the holder (its pid and
host, written into the lock file once it is held), or waits for it with wait=True.  The
kernel releases an flock when its process ends, however it ends (kill -9 included): the lock
file of a killed run is then taken over at once, and its stamp (the ended holder's pid) is
reported in `stale`.  A clean release removes the lock file while still holding it; a waiter
that had opened it takes the lock on an unlinked file, which filelock detects (no links
left) and retries on the new one.  Locks are taken in path order (two --wait runs of the
same outputs cannot deadlock).  An unwritable folder or a name too long for the lock file is
a one-line DLACError before anything else is made.
"""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..model.errors import OutputError
from .atomic import HOST, describe_os_error, shown

POLL_S = 0.1


def lock_path(path) -> Path:
    p = Path(path)
    return p.with_name(f".{p.name}.lock")


def holder(path) -> str:
    """Who holds the lock of `path`, from its stamp ("pid 123 on host ab12cd34"), or ''."""
    try:
        text = lock_path(path).read_text(errors="replace")[:200].split()
    except OSError:
        return ""
    if len(text) >= 2 and text[0].isdigit():
        where = "this host" if text[1] == HOST else f"host {text[1]}"
        return f"pid {text[0]} on {where}"
    return ""


@dataclass
class Held:
    paths: list = field(default_factory=list)
    stale: list = field(default_factory=list)      # stamps of ended holders whose lock was taken over


def _stamp(held: Held):
    def on_acquired(fd: int) -> None:
        old = os.pread(fd, 200, 0).decode(errors="replace").split()
        if old and old[0].isdigit() and int(old[0]) != os.getpid():
            held.stale.append(int(old[0]))        # its holder ended without releasing: killed
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {HOST}\n".encode(), 0)
    return on_acquired


@contextlib.contextmanager
def output_locks(paths, wait: bool = False):
    """Hold the locks of every output in `paths` (None entries skipped) for the block."""
    from filelock import FileLock, Timeout
    held = Held()
    targets = sorted({str(Path(p)) for p in paths if p is not None})
    with contextlib.ExitStack() as stack:
        for target in targets:
            lp = lock_path(target)
            lock = FileLock(str(lp), timeout=-1 if wait else 0, poll_interval=POLL_S, thread_local=False,
                            on_acquired=_stamp(held))
            try:
                _create(lp)                          # an uncreatable lock file: its error, not a wait
                lock.acquire()
            except Timeout:
                who = holder(target) or "another process"
                raise OutputError(f"cannot write {shown(target)}: another dlac run ({who}) is writing it; "
                                  f"wait for it with --wait, or choose another output") from None
            except OSError as e:
                raise OutputError(f"cannot write {shown(target)}: cannot create its lock file {shown(lp.name, 60)}: "
                                  f"{describe_os_error(e)}") from None
            stack.callback(_release, lock, lp)
            held.paths.append(target)
        yield held


def _create(lp: Path) -> None:
    try:
        os.close(os.open(lp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644))
    except FileExistsError:
        pass                                         # another run's (held, or left by a killed run)


def _release(lock, lp: Path) -> None:
    with contextlib.suppress(OSError):
        lp.unlink()                                  # still held: no one else has it
    lock.release()
