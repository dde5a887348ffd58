"""Helpers of the render tests: solved scenes (cached) and colour masks; image comparison is
explorer.regress's (the golden tests go through its pytest plugin)."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from explorer.regress.images import THRESHOLD, TOLERANCE, differing_share, load_png  # noqa: F401

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "golden"


@lru_cache(maxsize=None)
def solved(name: str):
    from explorer.io.scene import load_scene
    from explorer.pipeline.solve import solve_problems
    scene = load_scene(ROOT / "scenes" / f"{name}.toml")
    return scene, solve_problems(scene.problems)


def color_mask(img: np.ndarray, rgba, tol: float = 40.0) -> np.ndarray:
    rgb = np.asarray(rgba[:3]) * 255
    return np.linalg.norm(img.astype(float) - rgb, axis=2) < tol
