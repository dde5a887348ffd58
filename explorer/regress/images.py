"""Image comparison for golden tests: which pixels differ, their share, and a diff picture."""
from __future__ import annotations

import numpy as np

from ..model.errors import InputError
from .defaults import THRESHOLD, TOLERANCE  # noqa: F401 - the defaults, re-exported

HIGHLIGHT = (220, 0, 0)
FADE = 0.35             # the faded copy under the highlights: FADE x image + (1 - FADE) x white


def load_png(path) -> np.ndarray:
    """(H, W, 3) uint8 of a PNG (any mode, converted to RGB)."""
    from PIL import Image, UnidentifiedImageError
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"))
    except (OSError, UnidentifiedImageError) as e:
        raise InputError(f"cannot read image {path}: {e}") from None


def differing(a: np.ndarray, b: np.ndarray, threshold: int = THRESHOLD) -> np.ndarray | None:
    """(H, W) bool: the pixels where a channel differs by more than threshold; None when the
    sizes differ."""
    if a.shape != b.shape:
        return None
    return np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2) > threshold


def differing_share(a: np.ndarray, b: np.ndarray, threshold: int = THRESHOLD) -> float:
    """The share of differing pixels, 1.0 when the sizes differ."""
    d = differing(a, b, threshold)
    return 1.0 if d is None else float(np.mean(d))


def diff_image(new: np.ndarray, golden: np.ndarray, threshold: int = THRESHOLD) -> np.ndarray:
    """The differing pixels highlighted in red over a faded copy of the golden image.  Images
    of different sizes: the two side by side on white, the new one on the right, framed red."""
    d = differing(new, golden, threshold)
    if d is None:
        h, w = max(new.shape[0], golden.shape[0]), new.shape[1] + golden.shape[1] + 8
        out = np.full((h, w, 3), 255, np.uint8)
        out[:golden.shape[0], :golden.shape[1]] = (golden * FADE + 255 * (1 - FADE)).astype(np.uint8)
        x = golden.shape[1] + 8
        out[:new.shape[0], x:x + new.shape[1]] = new
        out[:, golden.shape[1] + 2:golden.shape[1] + 6] = HIGHLIGHT
        return out
    out = (golden * FADE + 255 * (1 - FADE)).astype(np.uint8)
    out[d] = HIGHLIGHT
    return out
