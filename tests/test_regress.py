"""`dlac regress` end to end on a user's folder of scenes: goldens written by --update, a
deliberate one-parameter change that fails and names the scene with a diff, a numeric change
below the pixel tolerance, missing goldens, bad input (one line, exit 2), deterministic bytes
across processes, the HTML report, and the pytest plugin (`pytest --dlac-golden`)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from explorer.cli import main
from explorer.io.render_spec import RenderVariant, parse_render
from explorer.model.errors import InputError
from explorer.regress import compare_numbers
from explorer.regress.images import diff_image, differing
from explorer.figure import text as T
from render_support import ROOT, load_png

DATA = ROOT / "tests" / "data" / "regress"
needs_fonts = pytest.mark.skipif(not T.has_dejavu(), reason="goldens use DejaVu Sans (fonts-dejavu-core)")


def run_cli(*argv, cwd=ROOT):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "explorer", *map(str, argv)], cwd=cwd, capture_output=True,
                          text=True, env=env, timeout=300)


def error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(("libEGL warning", "dlac: note"))]
    assert len(lines) == 1, err
    assert lines[0].startswith("dlac: error: ")
    return lines[0]


@pytest.fixture
def suite(tmp_path):
    """A copy of the example scenes and an empty golden folder."""
    scenes = tmp_path / "scenes"
    shutil.copytree(DATA / "scenes", scenes)
    return scenes, tmp_path / "golden", tmp_path / "out"


def regress(capsys, *argv) -> tuple[int, list[str]]:
    rc = main(["regress", *map(str, argv)])
    return rc, capsys.readouterr().out.splitlines()


def edit(path: Path, old: str, new: str):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


# ---------------------------------------------------------------------------------------------
# the [render] table
# ---------------------------------------------------------------------------------------------

def test_render_table_variants_inherit():
    plain, comb = parse_render({"size": "480x300", "map": True, "variants": {"comb": {"comb": True}}})
    assert plain == RenderVariant("", (480, 300), True, False) and plain.suffix == ""
    assert comb == RenderVariant("comb", (480, 300), True, True) and comb.suffix == ".comb"
    assert parse_render(None) == (RenderVariant(),)
    _, lim = parse_render({"variants": {"limit": {"choose": "limit", "include_rejected": True}}})
    assert lim.flags() == "--size 1600x1000 --choose limit --include-rejected"


@pytest.mark.parametrize("table,needle", [
    ({"sise": "480x300"}, "unknown key 'sise'"),
    ({"size": "480"}, "'size' must be WIDTHxHEIGHT"),
    ({"map": "yes"}, "'map' must be true or false"),
    ({"max_panels": 0}, "'max_panels' must be an integer >= 1"),
    ({"choose": "beauty"}, "'choose' must be one of energy, limit"),
    ({"include_rejected": 1}, "'include_rejected' must be true or false"),
    ({"variants": {"a b": {}}}, "name 'a b'"),
    ({"variants": {"x": {"variants": {}}}}, "unknown key 'variants'"),
    ({"variants": {"x": True}}, "must be a table"),
])
def test_render_table_errors(table, needle):
    with pytest.raises(InputError, match=needle):
        parse_render(table, "s.toml")


# ---------------------------------------------------------------------------------------------
# the command
# ---------------------------------------------------------------------------------------------

@needs_fonts
def test_update_then_pass(suite, capsys):
    scenes, golden, out = suite
    rc, lines = regress(capsys, scenes, "--golden", golden, "--update", "-o", out)
    assert rc == 0 and lines[0].startswith("updated c_arc") and lines[1].startswith("updated s_curve")
    assert sorted(p.name for p in golden.iterdir()) == ["c_arc.json", "c_arc.png", "s_curve.comb.png",
                                                         "s_curve.json", "s_curve.png"]
    assert not [p for p in golden.iterdir() if p.name.startswith(".")]            # no temporaries left
    rc, lines = regress(capsys, scenes, "--golden", golden, "-o", out)
    assert rc == 0 and [ln.split()[:2] for ln in lines[:2]] == [["ok", "c_arc"], ["ok", "s_curve"]]
    assert lines[-1] == "dlac regress: 2 scenes: 2 passed, 0 failed"
    assert not out.exists()                                                       # nothing to show
    rc, lines = regress(capsys, scenes, "--golden", golden, "--update")
    assert rc == 0 and all(ln.startswith("unchanged") for ln in lines)


@needs_fonts
def test_deliberate_change_fails_names_scene_and_writes_diff(suite, capsys):
    scenes, golden, out = suite
    assert regress(capsys, scenes, "--golden", golden, "--update")[0] == 0
    edit(scenes / "s_curve.toml", "theta1 = 20\n", "theta1 = 28\n")             # one parameter
    rc, lines = regress(capsys, scenes, "--golden", golden, "-o", out)
    assert rc == 1
    line = next(ln for ln in lines if "s_curve" in ln)
    assert line.startswith("FAIL    s_curve: ") and "of pixels differ" in line and "numbers: " in line
    assert "theta1 0.3490658504 -> 0.4886921906" in line                          # 20 deg -> 28 deg
    assert next(ln for ln in lines if "c_arc" in ln).startswith("ok")
    assert lines[-1].startswith("dlac regress: 2 scenes: 1 passed, 1 failed")
    diff = out / "s_curve.diff.png"
    assert str(diff) in line and (out / "s_curve.new.png").is_file() and (out / "s_curve.new.json").is_file()
    img = load_png(diff)
    red = np.all(img == (220, 0, 0), axis=2)
    assert red.sum() > 100                                                        # the moved curve
    assert np.all(img[~red] >= 255 * 0.65 - 1)                                     # over a faded copy
    assert regress(capsys, scenes, "--golden", golden, "--update")[0] == 0
    rc, lines = regress(capsys, scenes, "--golden", golden, "-o", out)
    assert rc == 0 and lines[-1].endswith("2 passed, 0 failed")


@needs_fonts
def test_numeric_change_below_pixel_tolerance_is_named(suite, capsys):
    scenes, golden, out = suite
    assert regress(capsys, scenes, "--golden", golden, "--update")[0] == 0
    edit(scenes / "c_arc.toml", "alpha = 0.5\n", "alpha = 0.5001\n")
    rc, lines = regress(capsys, scenes / "c_arc.toml", "--golden", golden, "-o", out, "--tolerance", "100%")
    assert rc == 1
    assert lines[0].startswith("FAIL    c_arc: numbers: problem 1 'alpha = 0.5': alpha 0.5 -> 0.5001")
    assert "of pixels differ" not in lines[0] and "energy" in lines[0]
    assert not (out / "c_arc.diff.png").exists() and (out / "c_arc.new.json").is_file()


@needs_fonts
def test_missing_golden_fails_with_a_clear_line(suite, capsys):
    scenes, golden, out = suite
    assert regress(capsys, scenes, "--golden", golden, "--update")[0] == 0
    (golden / "s_curve.comb.png").unlink()
    (golden / "c_arc.json").unlink()
    rc, lines = regress(capsys, scenes, "--golden", golden, "-o", out)
    assert rc == 1
    assert lines[0] == f"MISSING c_arc: no golden {golden / 'c_arc.json'} (dlac regress --update writes it)"
    assert lines[1] == f"MISSING s_curve: no golden {golden / 's_curve.comb.png'} (dlac regress --update writes it)"
    assert (out / "s_curve.comb.new.png").is_file()
    rc, lines = regress(capsys, scenes, "--golden", golden / "nowhere", "-o", out)
    assert rc == 1 and all(ln.startswith("MISSING") for ln in lines[:2])


@needs_fonts
def test_json_and_html_report(suite, capsys):
    scenes, golden, out = suite
    assert regress(capsys, scenes, "--golden", golden, "--update")[0] == 0
    edit(scenes / "s_curve.toml", "theta0 = 50\n", "theta0 = 58\n")
    report = out.parent / "report.html"
    rc, lines = regress(capsys, scenes, "--golden", golden, "-o", out, "--json", "--report", report)
    assert rc == 1
    doc = json.loads("\n".join(lines))
    assert doc["failed"] == 1 and doc["exit"] == 1
    by = {s["scene"]: s for s in doc["scenes"]}
    assert by["c_arc"]["status"] == "pass" and by["s_curve"]["status"] == "fail"
    assert [v["id"] for v in by["s_curve"]["variants"]] == ["s_curve", "s_curve.comb"]
    assert all(v["share"] > 0.005 and Path(v["diff"]).is_file() for v in by["s_curve"]["variants"])
    page = report.read_text()
    assert page.count("data:image/png;base64,") == 6                             # golden, new, diff x 2
    assert "s_curve" in page and "theta0" in page


def test_deterministic_bytes_across_processes(tmp_path):
    """Two processes render the same scenes to the same PNG (and JSON) bytes (Mesa llvmpipe)."""
    dirs = [tmp_path / "a", tmp_path / "b"]
    for d in dirs:
        r = run_cli("regress", DATA / "scenes", "--golden", d, "--update")
        assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in dirs[0].iterdir())
    assert names == sorted(p.name for p in dirs[1].iterdir()) and len(names) == 5
    for n in names:
        assert (dirs[0] / n).read_bytes() == (dirs[1] / n).read_bytes(), n


@needs_fonts
def test_the_committed_example_goldens_pass(capsys):
    rc, lines = regress(capsys, DATA / "scenes", "--golden", DATA / "golden")
    assert rc == 0, lines


@pytest.mark.parametrize("argv,needle", [
    (["nowhere.toml"], "no such scene file or folder"),
    (["{scenes}", "--tolerance", "2"], "--tolerance"),
    (["{scenes}", "--tolerance", "lots"], "--tolerance"),
    (["{scenes}", "--threshold", "300"], "--threshold"),
    (["{scenes}", "--golden", "{file}"], "not a folder"),
    (["{scenes}", "--report", "{tmp}/r.txt"], "must end with .html"),
    (["{scenes}", "--report", "{tmp}/no/r.html"], "does not exist"),
    (["{scenes}", "--backend", "nonesuch"], "nonesuch"),
    (["{bad}"], "not valid TOML"),
    (["{tmp}/empty"], "no scene"),
])
def test_bad_input_is_one_line(argv, needle, suite, capsys):
    scenes, golden, out = suite
    tmp = scenes.parent
    (tmp / "file").write_text("x")
    (tmp / "empty").mkdir()
    bad = tmp / "bad.toml"
    bad.write_text("= = =")
    fill = {"scenes": scenes, "file": tmp / "file", "tmp": tmp, "bad": bad}
    args = [a.format(**fill) for a in argv]
    if "--golden" not in args:
        args += ["--golden", str(golden)]
    assert main(["regress", *args]) == 2
    assert needle in error_line(capsys.readouterr().err)
    assert not golden.exists() and not out.exists()


@needs_fonts
def test_built_in_scenes_by_name(tmp_path, capsys):
    rc, lines = regress(capsys, "figure8", "--golden", ROOT / "tests" / "golden")
    assert rc == 0 and lines[0].startswith("ok      figure8 ")


def test_two_scenes_of_one_name(tmp_path, capsys):
    for d in ("a", "b"):
        (tmp_path / d).mkdir()
        shutil.copy(DATA / "scenes" / "c_arc.toml", tmp_path / d / "c_arc.toml")
    assert main(["regress", str(tmp_path / "a"), str(tmp_path / "b"), "--golden", str(tmp_path / "g")]) == 2
    assert "would share one golden" in error_line(capsys.readouterr().err)


# ---------------------------------------------------------------------------------------------
# the library
# ---------------------------------------------------------------------------------------------

def test_diff_image_marks_exactly_the_differing_pixels():
    rng = np.random.default_rng(7)
    golden = rng.integers(0, 256, (40, 60, 3), dtype=np.uint8)
    new = golden.copy()
    new[5:9, 10:20, 1] = np.clip(new[5:9, 10:20, 1].astype(int) + 100, 0, 255) - 0
    d = differing(new, golden, 48)
    img = diff_image(new, golden, 48)
    assert np.array_equal(np.all(img == (220, 0, 0), axis=2) & d, d)
    assert np.array_equal(img[~d], (golden[~d] * 0.35 + 255 * 0.65).astype(np.uint8))
    side = diff_image(new[:30], golden, 48)                           # sizes differ: side by side
    assert side.shape == (40, 60 + 60 + 8, 3)


def test_compare_numbers_names_each_change():
    fam = {"problem": 1, "name": "p", "shape": "S", "alpha": -1.0, "N": 10, "theta0": 1.0, "theta1": 0.5,
           "choice": 0, "members": [{"n": 4, "delta": 2.0, "energy": 30.0, "status": "ok"},
                                    {"n": 5, "delta": 0.5, "energy": 31.0, "status": "ok"}]}
    g = {"families": [fam]}
    assert compare_numbers(g, g) == []
    n = json.loads(json.dumps(g))
    n["families"][0]["members"][1]["energy"] = 29.0
    n["families"][0]["choice"] = 1
    diffs = compare_numbers(g, n)
    assert diffs == ["problem 1 'p': chosen member n = 4 -> n = 5",
                     "problem 1 'p', n = 5: energy 31 -> 29 (relative 6.5e-02)"]
    n["families"][0]["members"][1]["energy"] = 31.0 * (1 + 1e-9)
    n["families"][0]["choice"] = 0
    assert compare_numbers(g, n) == [] and compare_numbers(g, n, rtol=1e-12) != []
    assert compare_numbers(g, {"families": []}) == ["1 problems -> 0"]


# ---------------------------------------------------------------------------------------------
# the pytest plugin
# ---------------------------------------------------------------------------------------------

def test_pyproject_declares_the_plugin():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    eps = meta["project"]["entry-points"]["pytest11"]
    assert eps == {"explorer.regress.pytest_plugin": "explorer.regress.pytest_plugin"}
    import explorer.regress.pytest_plugin as plugin
    assert callable(plugin.pytest_addoption) and callable(plugin.pytest_collect_file)


def test_plugin_module_is_import_light():
    """pytest imports every pytest11 entry point at start-up, in every project that has
    dlac-explorer installed: the plugin module (and explorer.regress) loads no numpy, scipy,
    kernel or engine module until a regression check runs.  The package's own __init__ is
    bypassed here so that the check is the plugin's alone."""
    code = ("import sys, types; pkg = types.ModuleType('explorer'); pkg.__path__ = [sys.argv[1]]; "
            "sys.modules['explorer'] = pkg; import explorer.regress.pytest_plugin; "
            "print(' '.join(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "explorer")], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.split()
    heavy = [m for m in out if m.split(".")[0] in {"numpy", "scipy", "kernels", "pyopencl", "warp", "moderngl"}
             or (m.startswith("explorer.") and m not in {"explorer.regress", "explorer.regress.defaults",
                                                          "explorer.regress.pytest_plugin"})]
    assert "explorer.regress.pytest_plugin" in out and heavy == []


def _plugin_args() -> list[str]:
    """-p the plugin where its entry point is not installed (a checkout not pip-installed)."""
    from importlib.metadata import entry_points
    installed = any(ep.value == "explorer.regress.pytest_plugin" for ep in entry_points(group="pytest11"))
    return [] if installed else ["-p", "explorer.regress.pytest_plugin"]


@needs_fonts
def test_plugin_runs_a_folder_of_scenes(pytester, monkeypatch):
    """`pytest --dlac-golden DIR scenes/` in a user's project: one test per scene; a changed
    scene fails naming it and its diff; --dlac-update writes the goldens."""
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    shutil.copytree(DATA / "scenes", pytester.path / "scenes")
    shutil.copytree(DATA / "golden", pytester.path / "golden")
    args = [*_plugin_args(), "-p", "no:cacheprovider", "--dlac-golden", "golden", "scenes"]
    r = pytester.runpytest_subprocess(*args, "-v")
    r.assert_outcomes(passed=2)
    r.stdout.fnmatch_lines(["*scenes/c_arc.toml::c_arc PASSED*", "*scenes/s_curve.toml::s_curve PASSED*"])
    edit(pytester.path / "scenes" / "s_curve.toml", "theta1 = 20\n", "theta1 = 28\n")
    r = pytester.runpytest_subprocess(*args)
    r.assert_outcomes(passed=1, failed=1)
    r.stdout.fnmatch_lines(["*FAIL    s_curve: *% of pixels differ*diff*dlac-regress/s_curve.diff.png; variant comb: *"])
    assert (pytester.path / "dlac-regress" / "s_curve.diff.png").is_file()
    r = pytester.runpytest_subprocess(*args, "--dlac-update")
    r.assert_outcomes(passed=2)
    r = pytester.runpytest_subprocess(*args)
    r.assert_outcomes(passed=2)


@needs_fonts
def test_plugin_fixture_in_a_users_test(pytester, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    shutil.copytree(DATA / "scenes", pytester.path / "data")
    pytester.makepyfile(test_user="""
        import numpy as np

        def test_scene(dlac_golden):
            r = dlac_golden.check_scene("data/c_arc.toml")
            assert r.variants[0].id == "c_arc"

        def test_image(dlac_golden):
            img = np.full((240, 320, 3), 200, np.uint8)
            dlac_golden.check_image("flat", img, numbers={"families": []})
    """)
    args = [*_plugin_args(), "-p", "no:cacheprovider", "--dlac-golden", "g", "test_user.py"]
    r = pytester.runpytest_subprocess(*args)
    r.assert_outcomes(failed=2)
    r.stdout.fnmatch_lines(["*MISSING c_arc: no golden g/c_arc.png, g/c_arc.json (pytest --dlac-update writes it)*",
                            "*MISSING flat: no golden g/flat.png, g/flat.json*"])
    pytester.runpytest_subprocess(*args, "--dlac-update").assert_outcomes(passed=2)
    pytester.runpytest_subprocess(*args).assert_outcomes(passed=2)
    assert sorted(p.name for p in (pytester.path / "g").iterdir()) == ["c_arc.json", "c_arc.png", "flat.json",
                                                                        "flat.png"]


def test_regress_renders_what_dlac_render_draws(tmp_path, capsys):
    """The plain variant's golden has the bytes of `dlac render` with the [render] table's options."""
    golden = tmp_path / "g"
    assert main(["regress", str(DATA / "scenes" / "s_curve.toml"), "--golden", str(golden), "--update"]) == 0
    out = tmp_path / "r.png"
    assert main(["render", str(DATA / "scenes" / "s_curve.toml"), "-o", str(out), "--size", "480x300"]) == 0
    assert out.read_bytes() == (golden / "s_curve.png").read_bytes()
    out2 = tmp_path / "c.png"
    assert main(["render", str(DATA / "scenes" / "s_curve.toml"), "-o", str(out2), "--size", "640x360", "--comb"]) == 0
    assert out2.read_bytes() == (golden / "s_curve.comb.png").read_bytes()
