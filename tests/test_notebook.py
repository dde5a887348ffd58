"""The notebook API: explorer.notebook.sweep gives the rows of `dlac sweep` for the same problems;
families, solutions, curves and splines show themselves as SVG; docs/example.ipynb runs."""
from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import explorer
from explorer.cli import main
from explorer.model.errors import InputError
from explorer.notebook import sweep
from explorer.pipeline.sweep import FAMILY_SCHEMA

ROOT = Path(__file__).resolve().parent.parent
SVG = "{http://www.w3.org/2000/svg}"
THETA0 = [0.2, 0.7, 1.1]                 # radians (exact in the scene file and here)
THETA1 = [-0.9, -0.3, 0.25, 0.6]
ALPHA = [-2.0 / 3.0, -1.5]
N = [12, 25]


def test_sweep_has_the_rows_of_dlac_sweep(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text('angles = "radians"\n[defaults]\nalpha = -0.5\nN = 10\nstart = [0.5, -1.0]\nend = [3.0, 0.5]\n'
                     'theta0 = 0.1\ntheta1 = 0.1\n[sweep]\n'
                     f"theta0 = {THETA0}\ntheta1 = {THETA1}\nalpha = {[repr(a) for a in ALPHA]}\nN = {N}\n"
                     .replace("'", '"'))
    out = tmp_path / "s.parquet"
    assert main(["sweep", str(scene), "-o", str(out), "--backend", "numpy", "--quiet", "--two-sided", "auto"]) == 0
    want = pq.read_table(out)
    got = sweep(np.array(THETA0)[:, None, None, None], np.array(THETA1)[:, None, None], np.array(ALPHA)[:, None],
                np.array(N), start=(0.5, -1.0), end=(3.0, 0.5), backend="numpy")
    assert got.schema.remove_metadata() == FAMILY_SCHEMA
    assert got.num_rows == want.num_rows > len(THETA0) * len(THETA1) * len(ALPHA) * len(N)
    assert got.replace_schema_metadata(None).equals(want.replace_schema_metadata(None))
    meta = got.schema.metadata
    assert meta[b"dlac.table"] == b"family" and meta[b"dlac.backend"] == b"numpy" and meta[b"dlac.problems"] == b"48"
    chosen = got.filter(got["chosen"])
    assert len(set(chosen["problem"].to_pylist())) == chosen.num_rows > 0       # at most one a problem


def test_sweep_broadcasts_scalars_and_arrays():
    one = sweep(0.7, -0.3, -2 / 3, 24, backend="numpy")
    assert set(one["problem"].to_pylist()) == {0} and one.filter(one["chosen"]).num_rows == 1
    fam = explorer.solve(0, 0, 0.7, 1, 0, -0.3, alpha=-2 / 3, N=24)
    row = one.filter(one["chosen"]).to_pylist()[0]
    assert row["n"] == fam.chosen.n and row["energy"] == pytest.approx(fam.chosen.energy, rel=1e-12)
    grid = sweep(np.array([0.3, 0.9])[:, None], np.array([-0.5, 0.2, 0.4]), -1.0, np.array([20, 30, 40]),
                 backend="numpy")
    assert sorted(set(grid["problem"].to_pylist())) == list(range(6))
    per = {p: (t0, t1, n) for p, t0, t1, n in zip(*(grid[k].to_pylist() for k in ("problem", "theta0", "theta1", "N")))}
    assert per[0] == (0.3, -0.5, 20) and per[2] == (0.3, 0.4, 40) and per[4] == (0.9, 0.2, 30)   # C order
    assert grid.to_pandas()["chosen"].dtype == bool


@pytest.mark.parametrize("call, text", [
    (lambda: sweep(np.zeros(2), np.zeros(3), -1, 20), "broadcast"),
    (lambda: sweep(0.5, -0.3, -1, 20, criterion="nearest"), "unknown choice criterion"),
    (lambda: sweep(0.5, -0.3, -1, 1), "N must be"),
])
def test_bad_arguments_are_dlac_errors(call, text):
    with pytest.raises(InputError, match=text):
        call()


def test_limit_criterion_marks_the_member_of_the_families():
    t0, t1 = np.array([0.4, 0.8]), np.array([-0.6, 0.3])
    table = sweep(t0[:, None], t1, -1.5, 16, backend="numpy", criterion="limit")
    fams = explorer.solve_problems([explorer.G1Problem(0, 0, a, 1, 0, b, -1.5, 16) for a in t0 for b in t1],
                                   criterion="limit")
    chosen = {r["problem"]: r for r in table.filter(table["chosen"]).to_pylist()}
    assert sorted(chosen) == [i for i, f in enumerate(fams) if f.chosen is not None] and chosen
    for i, r in chosen.items():
        assert r["n"] == fams[i].chosen.n and r["energy"] == pytest.approx(fams[i].chosen.energy, rel=1e-12)


def _polylines(svg: str):
    root = ET.fromstring(svg.split("?>", 1)[1])
    assert root.tag == f"{SVG}svg" and not root.get("width").endswith("mm")          # pixels in a notebook
    return {g.get("id"): [np.array([[float(v) for v in p.split(",")] for p in pl.get("points").split()])
                          for pl in g.iter(f"{SVG}polyline")] for g in root.iter(f"{SVG}g") if g.get("id")}


def test_rich_display_of_families_solutions_curves_and_splines():
    fam = explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=-2 / 3, N=39)
    layers = _polylines(fam._repr_svg_())
    assert len(layers["chosen"]) == 1 and np.array_equal(layers["chosen"][0], fam.chosen.vertices)
    assert len(layers["family"]) + len(layers.get("rejected", [])) == len(fam.solutions) - 1
    assert len(layers["tangents"]) == 2
    for obj in (fam.chosen, fam.chosen.curve()):
        (curve,) = _polylines(obj._repr_svg_())["curve"]
        assert np.array_equal(curve, fam.chosen.vertices)
    lac = explorer.solve_lac(0, 0, math.radians(60), 1, 0, math.radians(30), -2 / 3)[0]
    assert len(_polylines(lac._repr_svg_())["curve"][0]) > 100
    sp = explorer.spline([(0, 0), (1, 0.5), (2, 0), (3, 0.4)], alpha=-1, N=15)
    spans = _polylines(sp._repr_svg_())["chosen"]
    assert len(spans) == 3 and np.array_equal(np.vstack([spans[0]] + [s[1:] for s in spans[1:]]), sp.vertices())


def test_example_notebook_runs():
    nb = json.loads((ROOT / "docs" / "example.ipynb").read_text())
    code = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]
    assert len(code) >= 4
    ns: dict = {}
    for i, src in enumerate(code):
        exec(compile(src, f"docs/example.ipynb cell {i}", "exec"), ns)      # noqa: S102 - the notebook's own code
    assert ns["table"].num_rows > ns["chosen"].num_rows > 0
    assert ns["design_map"].shape == (8, 11) and np.isfinite(ns["design_map"]).sum() == ns["chosen"].num_rows
    assert "<polyline" in ns["family"]._repr_svg_()
