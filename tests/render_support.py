"""Helpers of the render tests: solved scenes (cached), image comparison with a diff image."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "golden"
FAILURES = Path(__file__).resolve().parent / "_failures"
THRESHOLD = 48          # a pixel differs when a channel differs by more than this
TOLERANCE = 0.005       # share of differing pixels allowed


@lru_cache(maxsize=None)
def solved(name: str):
    from explorer.io.scene import load_scene
    from explorer.pipeline.solve import solve_problems
    scene = load_scene(ROOT / "scenes" / f"{name}.toml")
    return scene, solve_problems(scene.problems)


def load_png(path) -> np.ndarray:
    from PIL import Image
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def differing_share(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return 1.0
    d = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    return float(np.mean(d > THRESHOLD))


def save_failure(name: str, actual: np.ndarray, golden: np.ndarray | None) -> Path:
    """actual, golden and a diff (differing pixels red over the dimmed golden) under _failures/."""
    from PIL import Image
    FAILURES.mkdir(exist_ok=True)
    Image.fromarray(actual).save(FAILURES / f"{name}-actual.png")
    if golden is not None and golden.shape == actual.shape:
        Image.fromarray(golden).save(FAILURES / f"{name}-golden.png")
        d = np.abs(actual.astype(np.int16) - golden.astype(np.int16)).max(axis=2) > THRESHOLD
        diff = (golden * 0.35 + 255 * 0.65).astype(np.uint8)
        diff[d] = (220, 0, 0)
        Image.fromarray(diff).save(FAILURES / f"{name}-diff.png")
    return FAILURES / f"{name}-diff.png"


def color_mask(img: np.ndarray, rgba, tol: float = 40.0) -> np.ndarray:
    rgb = np.asarray(rgba[:3]) * 255
    return np.linalg.norm(img.astype(float) - rgb, axis=2) < tol
