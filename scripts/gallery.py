"""Render the figure scenes into docs/gallery/ (offscreen GL through the viewer, EGL).

    python scripts/gallery.py [--out docs/gallery] [--size 1200x750]

figure8/figure11: the viewer's figure (`dlac render`); figure1/figure6/figure10 and the
limit-versus-energy picture: explorer.curveplot; flow.gif: frames of `dlac flow` (each frame
rendered by GL, assembled into a GIF by Pillow).
"""
from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from explorer.io.atomic import write_bytes_atomic                       # noqa: E402
from explorer.cli.commands.render import parse_size                     # noqa: E402
from explorer.viewer.curveplot import bounds, curves_canvas, render_png    # noqa: E402
from explorer.io.export import Item, collect, smooth_curve             # noqa: E402
from explorer.io.scene import load_scene                               # noqa: E402
from explorer.pipeline.solve import solve_problems                           # noqa: E402


def scene_items(name, all_n=False, all_members=True, smooth=True, criterion="energy"):
    sc = load_scene(ROOT / "scenes" / f"{name}.toml")
    fams = solve_problems(sc.problems, all_n=all_n, criterion=criterion)
    return sc, fams, collect(sc, fams, all_members=all_members, smooth=smooth)


def limit_vs_energy(size):
    sc, fams, items = scene_items("limit_vs_energy", all_members=True, smooth=True)
    fam = fams[0]
    limit = solve_problems(sc.problems, criterion="limit")[0].choice
    out = [Item("member", "", 0, j, "ok", s.vertices) for j, s in enumerate(fam.solutions)
           if j not in (fam.choice, limit)]
    out.append(Item("lac", "smooth LAC", 0, None, "ok", smooth_curve(fam).points(2001)))
    out.append(Item("dqac", f"minimum energy (n = {fam.chosen.n})", 0, fam.choice, "ok", fam.chosen.vertices))
    s = fam.solutions[limit]
    out.append(Item("dqac", f"limit-consistent (n = {s.n})", 1, limit, "ok", s.vertices))
    return curves_canvas(out, "S-shaped dLAC, alpha = -1, N = 160: minimum energy vs limit-consistent "
                              "(dashed: smooth LAC)", size)


def flow_gif(size, steps=120, every=6) -> bytes:
    from PIL import Image
    from explorer.theory.flow import evolve
    sc = load_scene(ROOT / "scenes" / "flow.toml")
    from explorer.theory.flow import constant_turning
    results = []
    for c in (c for c in sc.curves if c.kind == "dqac"):
        V = c.points()
        k = constant_turning(V)
        results.append((c.name, evolve(V, steps, 0.1 * k * k, "riccati", c.alpha - 1.0)))
    frames = list(range(0, steps + 1, every))
    box = bounds([r.vertices[m] for _, r in results for m in frames])
    canvases = [curves_canvas([Item("dqac", n, None, None, "ok", r.vertices[m]) for n, r in results],
                              f"discrete Burgers flow (39)-(42), step {m}", size, box) for m in frames]
    images = [Image.open(io.BytesIO(b)).convert("P", palette=Image.ADAPTIVE) for b in render_png(canvases)]
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=120, loop=0)
    return buf.getvalue()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=str(ROOT / "docs" / "gallery"))
    ap.add_argument("--size", default="1200x750")
    args = ap.parse_args(argv)
    size = parse_size(args.size)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from explorer.viewer import create_context, encode_png, render_scene
    ctx = create_context()
    try:
        for name in ("figure8", "figure11"):
            sc = load_scene(ROOT / "scenes" / f"{name}.toml")
            write_bytes_atomic(out / f"{name}.png", encode_png(render_scene(sc, solve_problems(sc.problems),
                                                                            size=size, ctx=ctx)))
    finally:
        ctx.release()
    canvases = {}
    for name, all_n in (("figure1", False), ("figure6", False), ("figure10", True)):
        sc, _, items = scene_items(name, all_n=all_n)
        canvases[name] = curves_canvas(items, sc.title, size)
    canvases["limit_vs_energy"] = limit_vs_energy(size)
    for (name, _), data in zip(canvases.items(), render_png(canvases.values())):
        write_bytes_atomic(out / f"{name}.png", data)
    write_bytes_atomic(out / "flow.gif", flow_gif((size[0] // 2, size[1] // 2)))
    print(f"wrote {len(canvases) + 3} images to {out}")


if __name__ == "__main__":
    main()
