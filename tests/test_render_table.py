"""A scene's [render] table drives `dlac render`, `dlac export` (PNG size, choose,
include_rejected) and `dlac view` (window size, maps and comb shown from the start); a flag
given on the command line overrides its key; `dlac render --help` says so."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from explorer.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
BODY = ('[defaults]\nalpha = "-2/3"\nN = 39\nstart = [0.0, 0.0]\nend = [1.0, 0.0]\n'
        '[[problem]]\nname = "a"\ntheta0 = 60\ntheta1 = 20\n[[problem]]\nname = "b"\ntheta0 = 85\ntheta1 = 20\n')
TABLE = '[render]\nsize = "640x400"\nmap = true\ncomb = true\nmax_panels = 1\nchoose = "limit"\ninclude_rejected = true\n'


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "my.toml"
    path.write_text(BODY + TABLE + '[render.variants.small]\nsize = "400x250"\nmap = false\n')
    return str(path)


@pytest.fixture
def plain(tmp_path):
    path = tmp_path / "plain.toml"
    path.write_text(BODY)
    return str(path)


@pytest.fixture
def captured(monkeypatch):
    """dlac render's figure and solve calls, recorded (the real ones still run)."""
    from explorer.cli.commands import render
    calls = {}
    real_png = render.render_png

    def png(scene, families, **kw):
        calls["png"] = kw
        calls["families"] = families
        return real_png(scene, families, **kw)
    monkeypatch.setattr(render, "render_png", png)
    return calls


def png_size(path):
    from PIL import Image
    with Image.open(path) as im:
        return im.size


def test_render_takes_every_key_of_the_table(tmp_path, scene, captured):
    out = tmp_path / "my.png"
    assert main(["render", scene, "-o", str(out)]) == 0
    assert png_size(out) == (640, 400)
    kw = captured["png"]
    assert (kw["size"], kw["map_"], kw["comb"], kw["max_panels"]) == ((640, 400), True, True, 1)
    fams = captured["families"]
    assert all(f.criterion == "limit" for f in fams)
    assert any(s.status != "ok" for f in fams for s in f.solutions)          # include_rejected: (83) kept


def test_render_flags_override_the_table(tmp_path, scene, captured):
    out = tmp_path / "flags.png"
    assert main(["render", scene, "-o", str(out), "--size", "480x300", "--no-map", "--no-comb", "--max-panels", "4",
                 "--choose", "energy", "--no-include-rejected"]) == 0
    assert png_size(out) == (480, 300)
    kw = captured["png"]
    assert (kw["size"], kw["map_"], kw["comb"], kw["max_panels"]) == ((480, 300), False, False, 4)
    fams = captured["families"]
    assert all(f.criterion == "energy" for f in fams) and all(s.status == "ok" for f in fams for s in f.solutions)
    assert main(["render", scene, "-o", str(out), "--variant", "small"]) == 0
    assert png_size(out) == (400, 250) and captured["png"]["map_"] is False and captured["png"]["comb"] is True


def test_render_defaults_without_a_table(tmp_path, plain, captured):
    out = tmp_path / "plain.png"
    assert main(["render", plain, "-o", str(out), "--size", "400x250"]) == 0
    kw = captured["png"]
    assert (kw["map_"], kw["comb"], kw["max_panels"]) == (False, False, 12)
    assert all(f.criterion == "energy" for f in captured["families"])


def test_unknown_variant_is_one_line(tmp_path, scene, capsys):
    assert main(["render", scene, "-o", str(tmp_path / "x.png"), "--variant", "huge"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no render variant 'huge'" in err[0] and "small" in err[0]


def test_export_takes_size_choose_and_include_rejected(tmp_path, scene):
    out = tmp_path / "my.json"
    assert main(["export", scene, "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    fams = doc["families"] if isinstance(doc, dict) else doc
    assert all(f["criterion"] == "limit" for f in fams)
    assert any(s["status"] != "ok" for f in fams for s in f["solutions"])
    assert main(["export", scene, "-o", str(out), "--choose", "energy", "--no-include-rejected"]) == 0
    fams = json.loads(out.read_text())
    fams = fams["families"] if isinstance(fams, dict) else fams
    assert all(f["criterion"] == "energy" for f in fams) and all(s["status"] == "ok" for f in fams for s in f["solutions"])
    png = tmp_path / "my.png"
    assert main(["export", scene, "-o", str(png)]) == 0 and png_size(png) == (640, 400)
    assert main(["export", scene, "-o", str(png), "--size", "420x260"]) == 0 and png_size(png) == (420, 260)


def test_view_takes_size_map_and_comb(monkeypatch, scene, plain):
    import explorer.viewer.window as window
    seen = {}

    def fake_view(scene, backend, size, problem, screenshot, frames, script, save_dir, *more):
        seen.update(size=size, keys=[e.name for e in script if e.kind == "key"])
        return 0
    monkeypatch.setattr(window, "view", fake_view)
    assert main(["view", scene, "--backend", "numpy"]) == 0
    assert seen == {"size": (640, 400), "keys": ["m", "c"]}
    assert main(["view", scene, "--backend", "numpy", "--size", "900x600", "--no-map"]) == 0
    assert seen == {"size": (900, 600), "keys": ["c"]}
    assert main(["view", plain, "--backend", "numpy"]) == 0
    assert seen == {"size": (1280, 800), "keys": []}


def test_render_help_names_the_table():
    sub = build_parser()._subparsers._group_actions[0].choices["render"]
    text = " ".join(sub.format_help().split())
    assert "[render] table" in text and "overrides" in text and "--no-map" in text
    for flag in ("--size", "--map", "--comb", "--max-panels", "--choose", "--include-rejected"):
        help_line = next(a.help for a in sub._actions if flag in a.option_strings)
        assert "[render]" in help_line, flag
