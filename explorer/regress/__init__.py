"""Render regression tests of any folder of scenes (`dlac regress`, and `pytest --dlac-golden`
through explorer.regress.pytest_plugin): golden PNGs per render variant, the numbers behind
them, diff images and an HTML report.  Sits above explorer.viewer (it renders) and below the
CLI.  Names are loaded on first use, so that the pytest plugin starts light."""
from __future__ import annotations

import importlib

from .defaults import RTOL, THRESHOLD, TOLERANCE

_NAMES = {
    "check": ("FAIL", "MISSING", "PASS", "UNCHANGED", "UPDATED", "SceneResult", "Settings", "VariantResult",
              "check_image", "check_numbers", "check_scene", "render_variants", "scene_files", "update_scene"),
    "images": ("diff_image", "differing", "differing_share", "load_png"),
    "numbers": ("compare_numbers", "scene_numbers"),
    "report": ("report_html", "write_report"),
}
_WHERE = {name: mod for mod, names in _NAMES.items() for name in names}
__all__ = ["RTOL", "THRESHOLD", "TOLERANCE", "run", *sorted(_WHERE)]


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run(paths, settings, update: bool = False, ctx=None, on_result=None) -> list:
    """Check (or with update, write the goldens of) every scene of `paths` (files or folders).
    Every scene is loaded before any is rendered, so that bad input stops the run at once.
    on_result(result) after each scene."""
    from ..io.scene import load_scene
    from ..figure import create_context
    from .check import check_scene, scene_files, update_scene
    files = scene_files(paths)
    scenes = [(f, load_scene(f)) for f in files]
    own = ctx is None
    ctx = create_context() if own else ctx
    results = []
    try:
        for f, scene in scenes:
            r = (update_scene if update else check_scene)(f, settings, ctx, scene)
            results.append(r)
            if on_result:
                on_result(r)
    finally:
        if own:
            ctx.release()
    return results
