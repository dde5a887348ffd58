"""An HTML report of a regression run, one self-contained file for CI artefacts: a table of the
scenes, and for every failing render the golden, the new render and the diff side by side
(the PNGs embedded as data URIs)."""
from __future__ import annotations

import base64
import html
from pathlib import Path

from ..io.atomic import write_bytes_atomic
from .check import FAIL, MISSING, PASS, SceneResult

STYLE = """
body { font: 14px/1.45 'DejaVu Sans', sans-serif; margin: 24px; color: #222; }
table { border-collapse: collapse; margin-bottom: 24px; }
td, th { padding: 4px 10px; border-bottom: 1px solid #ddd; text-align: left; vertical-align: top; }
.pass { color: #2e7d32; } .fail, .missing { color: #c62828; font-weight: bold; } .updated { color: #1565c0; }
.row { display: flex; gap: 12px; align-items: flex-start; margin: 8px 0 28px; }
figure { margin: 0; flex: 1; } figure img { width: 100%; border: 1px solid #ccc; image-rendering: pixelated; }
figcaption { font-size: 12px; color: #555; }
"""


def _img(path) -> str:
    if path is None or not Path(path).is_file():
        return "<p>(none)</p>"
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return f'<img alt="{html.escape(Path(path).name)}" src="data:image/png;base64,{data}">'


def report_html(results: list[SceneResult], title: str = "dlac regress") -> str:
    counts = {k: sum(r.status == k for r in results) for k in (PASS, FAIL, MISSING)}
    out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
           f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1>",
           f"<p>{len(results)} scenes: {counts[PASS]} passed, {counts[FAIL]} failed, {counts[MISSING]} missing a golden.</p>",
           "<table><tr><th>scene</th><th>status</th><th>what</th></tr>"]
    for r in results:
        out.append(f"<tr><td><a href='#{html.escape(r.name)}'>{html.escape(r.name)}</a></td>"
                   f"<td class='{r.status}'>{r.status}</td><td>{html.escape(r.message)}</td></tr>")
    out.append("</table>")
    for r in results:
        if not r.failed:
            continue
        out.append(f"<h2 id='{html.escape(r.name)}'>{html.escape(r.name)} <span class='{r.status}'>{r.status}</span></h2>")
        out.append(f"<p><code>{html.escape(r.path)}</code></p>")
        if r.numbers:
            out.append("<p>numbers that changed:</p><ul>" + "".join(f"<li>{html.escape(d)}</li>" for d in r.numbers)
                       + "</ul>")
        for v in r.variants:
            if v.status == PASS:
                continue
            share = "" if v.share is None else f" \u00b7 {v.share:.3%} of pixels differ"
            out.append(f"<h3>{html.escape(v.id)}{share} {html.escape(v.note)}</h3><div class='row'>")
            for cap, path in (("golden", v.golden), ("new", v.new), ("diff", v.diff)):
                out.append(f"<figure>{_img(path)}<figcaption>{cap}</figcaption></figure>")
            out.append("</div>")
    out.append("</body></html>\n")
    return "\n".join(out)


def write_report(results: list[SceneResult], path, title: str = "dlac regress") -> None:
    write_bytes_atomic(path, report_html(results, title).encode())
