"""Render the gallery of README.md into docs/gallery/: every picture is one `dlac` command.

    python scripts/gallery.py [--out docs/gallery] [--size 1200x750]

Each image is made by the command printed beside it (run here in-process through
explorer.cli.main, the same code as the `dlac` script), so any of them can be redone by hand;
flow.gif is assembled by Pillow from the frame PNGs that `dlac flow --png` writes.
"""
from __future__ import annotations

import argparse
import io
import shlex
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from explorer.cli import main as dlac                                  # noqa: E402
from explorer.cli.render_flags import parse_size                      # noqa: E402
from explorer.io.atomic import write_bytes_atomic                      # noqa: E402

PICTURES = {                       # file: the dlac command (without -o and --size)
    "figure1.png": ["render", "figure1"],
    "figure6.png": ["render", "figure6"],
    "figure8.png": ["render", "figure8"],
    "figure10.png": ["render", "figure10"],
    "figure11.png": ["render", "figure11"],
    "limit_vs_energy.png": ["export", "limit_vs_energy", "--format", "png", "--all-members", "--smooth",
                            "--choose", "energy,limit"],
    "spline.png": ["spline", "spline"],
}
OUTPUT_FLAG = {"spline": "--render"}    # the command's flag for the picture (default -o)
FLOW = ["flow", "flow", "--steps", "120", "--every", "6", "--png"]


def run(args: list[str]) -> None:
    print("dlac " + " ".join(shlex.quote(a) for a in args))
    code = dlac(args)
    if code:
        raise SystemExit(f"gallery: `dlac {' '.join(args)}` failed with exit code {code}")


def flow_gif(size: tuple[int, int]) -> bytes:
    from PIL import Image
    with tempfile.TemporaryDirectory() as tmp:
        run(FLOW + ["--size", f"{size[0]}x{size[1]}", "-o", str(Path(tmp) / "flow")])
        frames = sorted((Path(tmp) / "flow").glob("frame_*.png"))
        images = [Image.open(f).convert("P", palette=Image.ADAPTIVE) for f in frames]
        buf = io.BytesIO()
        images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=120, loop=0)
    return buf.getvalue()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "docs" / "gallery"))
    ap.add_argument("--size", default="1200x750")
    args = ap.parse_args(argv)
    w, h = parse_size(args.size)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, cmd in PICTURES.items():
        run(cmd + ["--size", f"{w}x{h}", OUTPUT_FLAG.get(cmd[0], "-o"), str(out / name)])
    write_bytes_atomic(out / "flow.gif", flow_gif((max(w // 2, 200), max(h // 2, 200))))
    print(f"wrote {len(PICTURES) + 1} images to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
