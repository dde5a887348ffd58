"""PNG output of `dlac export` and `dlac flow` through the viewer's offscreen GL renderer."""
import io
import json
from pathlib import Path

import numpy as np
from PIL import Image

from explorer.cli import main

SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"


def read_png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def has_colour(img, rgba, tol=40):
    target = np.array(rgba[:3]) * 255
    return np.any(np.all(np.abs(img.astype(float) - target) < tol, axis=-1))


def test_export_png(tmp_path):
    out = tmp_path / "f6.png"
    assert main(["export", str(SCENE_DIR / "figure6.toml"), "--format", "png", "--size", "480x320", "--out", str(out)]) == 0
    img = read_png(out)
    assert img.shape == (320, 480, 3)
    from explorer.figure.curveplot import COLOURS
    assert has_colour(img, COLOURS[0]) and has_colour(img, COLOURS[3])     # first and fourth curve drawn
    assert main(["export", str(SCENE_DIR / "figure6.toml"), "--format", "png"]) == 2   # needs --out


def test_flow_png_frames(tmp_path):
    out = tmp_path / "flow"
    assert main(["flow", str(SCENE_DIR / "flow.toml"), "--steps", "20", "--every", "10", "--png", "--size", "400x300",
                 "--out", str(out)]) == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["frame_0000.png", "frame_0010.png", "frame_0020.png"]
    a, b = read_png(out / "frame_0000.png"), read_png(out / "frame_0020.png")
    assert a.shape == (300, 400, 3) and np.any(a != b)                       # the curves moved
    assert json.loads((out / "summary.json").read_text())["steps"] == 20
