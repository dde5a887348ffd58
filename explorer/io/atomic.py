"""The atomic writer and the output-path check of explorer.model.atomic under io's name (the
model layer holds the one implementation, which explorer.model.curve's exports use too)."""
from ..model.atomic import (HOST, atomic_path, check_target, clean_stale, describe_os_error, fsync_folder, shown,
                            write_bytes_atomic)

__all__ = ["HOST", "atomic_path", "check_target", "clean_stale", "describe_os_error", "fsync_folder", "shown",
           "write_bytes_atomic"]
