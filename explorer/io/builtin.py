"""The built-in scenes: the repository's scenes/*.toml, shipped in the package as
explorer/scenes/ (setup.py copies them at build time; an editable install or a source
checkout reads scenes/ beside the package).  A scene argument is a path when that file exists,
else the name of a built-in scene, with or without .toml: `dlac solve --scene figure11`."""
from __future__ import annotations

import importlib.resources
from pathlib import Path

from ..model.errors import InputError


def scenes_dir() -> Path | None:
    """The folder of the built-in scenes (None if this installation has none)."""
    packaged = importlib.resources.files("explorer") / "scenes"
    if packaged.is_dir():
        return Path(str(packaged))
    checkout = Path(__file__).resolve().parents[2] / "scenes"    # source checkout, editable install
    return checkout if checkout.is_dir() and (checkout.parent / "explorer").is_dir() else None


def builtin_scenes() -> dict[str, Path]:
    """Built-in scene name -> file, sorted by name."""
    folder = scenes_dir()
    return {p.stem: p for p in sorted(folder.glob("*.toml"))} if folder else {}


def resolve_scene(arg) -> Path:
    """The scene file an argument names: an existing file, else a built-in scene by name."""
    p = Path(arg)
    if p.is_file():
        return p
    text = str(arg)
    name = text[:-5] if text.endswith(".toml") else text
    if "/" not in text and "\\" not in text:
        found = builtin_scenes().get(name)
        if found is not None:
            return found
    known = ", ".join(builtin_scenes()) or "none in this installation"
    reason = "is a folder" if p.is_dir() else "no such file"
    raise InputError(f"cannot read scene {arg}: {reason}, and not a built-in scene (built-in: {known})")
