"""No output onto an input: a path the command would write that is a file it reads (the same
file by name, through a symbolic link or a hard link) is refused before anything is made.

    refuse_inputs(outputs=[out, candidates], inputs=[scene_file])
    refuse_inputs(folders=[(out_dir, FLOW_NAMES)], inputs=[scene_file])   # files written in a folder
"""
from __future__ import annotations

import os
import re
from pathlib import Path

from ..model.errors import OutputError
from .atomic import shown


def same_file(a, b) -> bool:
    """a and b name one file: the same resolved path, or the same inode (a hard link)."""
    try:
        if os.path.realpath(a) == os.path.realpath(b):
            return True
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def refuse_inputs(outputs=(), inputs=(), folders=()) -> None:
    """DLACError (one line) where an output is one of the inputs, or an input lies in a folder of
    `folders` ((folder, regex of the names written there)) under a name the command writes."""
    inputs = [Path(p) for p in inputs if p is not None]
    for out in outputs:
        if out is None:
            continue
        for inp in inputs:
            if same_file(out, inp):
                raise OutputError(f"refusing to write {shown(out)}: it is the input {shown(inp)}, which this "
                                  f"command reads; nothing was written (choose another output)")
    for folder, names in folders:
        for inp in inputs:
            if re.fullmatch(names, inp.name) and same_file(Path(folder) / inp.name, inp):
                raise OutputError(f"refusing to write into {shown(folder)}: it would overwrite the input "
                                  f"{shown(inp)}, which this command reads; nothing was written")
