"""Atomic output, the one writer of the package: write to a temporary file beside the target,
then rename over it; and check_target, the one check of an output path before any work.

Temporary names are `.NAME.HOST.PID.XXXXXXXX` + suffix (HOST a short hash of the host name, PID
the writing process), so that a later write of the same target removes those of a process of
this host that no longer runs (a killed run's leftovers) and leaves a live writer's alone.
durable=True also flushes the file to disk before the rename and the folder's entry after it
(fsync both): a file that exists under its name has all its bytes, what a manifest that names
it relies on (explorer.io.distributed, the resumable sweep of explorer.io.parquet).
It lives in the model layer, the lowest that writes (explorer.model.curve's exports), so that
every layer above imports it; a failure is an OutputError (a DLACError and an OSError), one line.
"""
from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import socket
import tempfile
from pathlib import Path

from .errors import DLACError, OutputError

HOST = hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]


def _prefix(target: Path, pid: int | None = None) -> str:
    return f".{target.name}.{HOST}.{os.getpid() if pid is None else pid}."


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True                                 # someone else's process: alive
    return True


def clean_stale(path) -> int:
    """Remove the temporary files of `path` left by processes of this host that have ended;
    returns how many.  Never fails (a file that cannot be removed stays)."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    head = f".{target.name}.{HOST}."
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for e in entries:
        if not e.name.startswith(head):
            continue
        pid = e.name[len(head):].split(".", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid() or _alive(int(pid)):
            continue
        with contextlib.suppress(OSError):
            os.unlink(e.path)
            removed += 1
    return removed


def describe_os_error(e: OSError) -> str:
    """An OSError in a few words: its strerror (ENOSPC: "No space left on device"), else the
    first 120 characters of its text (pyarrow's errors carry no errno)."""
    text = e.strerror or str(e) or type(e).__name__
    return text if len(text) <= 120 else text[:117] + "..."


def shown(path, limit: int = 100) -> str:
    """A path for a message: at most `limit` characters (a 5000-character name is cut)."""
    s = str(path)
    return s if len(s) <= limit else f"{s[: limit // 2]}...{s[-limit // 2 + 3:]} ({len(s):,} characters)"


def check_target(path, *, folder_ok: bool = False, writable: bool = False) -> Path:
    """The output target as a Path, checked before any work: OutputError (one line) where it is
    a folder (folder_ok: an output that is a folder, made or reused), its folder is missing, its
    name cannot be looked up (ENAMETOOLONG and the like) or, writable=True, the folder it is
    written in (the target itself where folder_ok and it exists) is not writable."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        is_dir = target.is_dir()
        if is_dir and not folder_ok:
            raise OutputError(f"cannot write {shown(path)}: it is a folder")
        if not folder.is_dir():
            raise OutputError(f"cannot write {shown(path)}: folder {shown(folder)} does not exist")
        os.stat(folder / target.name) if target.name else None
    except FileNotFoundError:
        pass
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(f"cannot write {shown(path)}: {describe_os_error(e)}") from None
    if writable:
        where = target if folder_ok and is_dir else folder
        if not os.access(where, os.W_OK):
            raise OutputError(f"cannot write {shown(path)}: folder {shown(where)} is not writable")
    return target


def fsync_folder(folder) -> None:
    with contextlib.suppress(OSError):              # not every file system can open a folder
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path, suffix: str = "", durable: bool = False):
    """Yield a temporary path in the target's folder; on success rename it to `path`.

    Nothing is left behind on failure; stale temporary files of the same target are removed
    first (clean_stale).  A folder as target or an unwritable folder is an OutputError (one line)."""
    target = check_target(path)
    folder = target.parent if str(target.parent) else Path(".")
    clean_stale(target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=_prefix(target), suffix=suffix or ".tmp", dir=folder)
    except OSError as e:
        raise OutputError(f"cannot write {shown(path)}: {describe_os_error(e)}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        try:
            yield tmp                             # what the caller writes: every OSError is the output's
            os.chmod(tmp, 0o666 & ~umask)         # mkstemp makes 0600; outputs are ordinary files
            if durable:
                with open(tmp, "rb+") as f:
                    os.fsync(f.fileno())
            os.replace(tmp, target)
        except OSError as e:
            if isinstance(e, DLACError):            # the caller's own one-line error (an OutputError)
                raise
            if e.errno in (errno.EISDIR, errno.ENOTEMPTY, errno.EEXIST):
                raise OutputError(f"cannot write {shown(path)}: it is a folder") from None
            raise OutputError(f"cannot write {shown(path)}: {describe_os_error(e)}") from None
        if durable:
            fsync_folder(folder)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_bytes_atomic(path, data: bytes, durable: bool = False) -> None:
    """Write `data` to `path` atomically (atomic_path); durable=True: fsync the file and its folder."""
    with atomic_path(path, durable=durable) as tmp:
        Path(tmp).write_bytes(data)
