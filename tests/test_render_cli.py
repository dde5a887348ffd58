"""`dlac render` end to end, and its bad input: one line, exit 2, no PNG and no temporary left."""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from explorer.cli import main
from render_support import ROOT, load_png

SCENE = str(ROOT / "scenes" / "figure11.toml")


def run_cli(*argv, env=None):
    return subprocess.run([sys.executable, "-m", "explorer", *argv], cwd=ROOT, capture_output=True,
                          text=True, env={**os.environ, **(env or {})}, timeout=300)


def only_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("libEGL warning")]
    assert len(lines) == 1, err
    assert lines[0].startswith("dlac: error: ")
    return lines[0]


def test_render_writes_png(tmp_path):
    out = tmp_path / "f11.png"
    assert main(["render", SCENE, "-o", str(out), "--size", "640x400", "--map", "--comb"]) == 0
    img = load_png(out)
    assert img.shape == (400, 640, 3) and img.std() > 10
    assert [p.name for p in tmp_path.iterdir()] == ["f11.png"]


def test_render_cli_is_deterministic(tmp_path):
    outs = [tmp_path / "a.png", tmp_path / "b.png"]
    for o in outs:
        r = run_cli("render", SCENE, "-o", str(o), "--size", "800x500")
        assert r.returncode == 0, r.stderr
    digests = {hashlib.sha256(o.read_bytes()).hexdigest() for o in outs}
    assert len(digests) == 1


@pytest.mark.parametrize("size", ["abc", "100", "10x10", "1600x0", "99999x500", "-5x100", "1600x1000x3"])
def test_bad_size(size, tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main(["render", SCENE, "-o", str(out), "--size", size]) == 2
    line = only_error_line(capsys.readouterr().err)
    assert "--size" in line
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("where", ["missing_dir/out.png", "/proc/dlac-out.png", "out.jpg"])
def test_unwritable_output(where, tmp_path, capsys):
    out = where if where.startswith("/") else str(tmp_path / where)
    assert main(["render", SCENE, "-o", out]) == 2
    only_error_line(capsys.readouterr().err)
    assert not Path(out).exists()
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("text,needle", [
    (None, "cannot read scene"),
    ("this is = = not toml", "not valid TOML"),
    ('[defaults]\nalpha = -1\nN = 10\ntheta0 = 30\ntheta1 = 20\nbogus = 3\n', "unknown key"),
])
def test_scene_errors(text, needle, tmp_path, capsys):
    scene = tmp_path / "s.toml"
    if text is not None:
        scene.write_text(text)
    out = tmp_path / "o.png"
    assert main(["render", str(scene), "-o", str(out)]) == 2
    assert needle in only_error_line(capsys.readouterr().err)
    assert not out.exists()


def test_unknown_backend(tmp_path, capsys):
    out = tmp_path / "o.png"
    assert main(["render", SCENE, "-o", str(out), "--backend", "nonesuch"]) == 2
    assert "nonesuch" in only_error_line(capsys.readouterr().err)
    assert not list(tmp_path.iterdir())


def test_no_gl_driver_names_what_to_install(tmp_path):
    """Without an EGL vendor (libglvnd finds none), the message says what to install."""
    out = tmp_path / "o.png"
    r = run_cli("render", SCENE, "-o", str(out),
                env={"__EGL_VENDOR_LIBRARY_FILENAMES": str(tmp_path / "none.json")})
    assert r.returncode == 2, r.stderr
    line = only_error_line(r.stderr)
    assert "apt-get install libegl1 libgl1-mesa-dri" in line
    assert not list(tmp_path.iterdir())


def test_empty_family_is_not_an_error(tmp_path):
    scene = tmp_path / "empty.toml"
    scene.write_text('[defaults]\nalpha = "-2/3"\nN = 3\ntheta0 = 60\ntheta1 = 45\n')
    out = tmp_path / "e.png"
    assert main(["render", str(scene), "-o", str(out), "--size", "640x400"]) == 0
    assert out.exists()
