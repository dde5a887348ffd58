"""`dlac solve`: the JSON contract and one-line errors with exit code 2."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"


def dlac(*args):
    return subprocess.run([sys.executable, "-m", "explorer", *args], capture_output=True, text=True)


def test_json_contract_s():
    r = dlac("solve", "--alpha", "-2/3", "--N", "39", "--theta0", "60", "--theta1", "30", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["shape"] == "S" and out["N"] == 39 and out["alpha"] == pytest.approx(-2 / 3)
    assert len(out["solutions"]) == 3 and out["choice"] == 0
    s = out["solutions"][0]
    assert set(s) >= {"n", "delta", "z", "beta", "kappa", "energy", "energy_direct", "status", "vertices"}
    assert s["beta"] is None and s["n"] == 23 and s["status"] == "ok"
    assert len(s["vertices"]) == 41


def test_json_contract_c_world_frame():
    r = dlac("solve", "--alpha", "0.5", "--N", "14", "--theta0", "100", "--theta1", "20",
             "--start", "-1,2", "--end", "1,3", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    s = out["solutions"][out["choice"]]
    assert out["shape"] == "C" and s["n"] is None and s["delta"] is None and s["z"] is None
    assert s["beta"] > 0
    assert s["vertices"][0] == pytest.approx([-1, 2], abs=1e-12)
    assert s["vertices"][-1] == pytest.approx([1, 3], abs=1e-12)
    assert len(s["vertices"]) == 16


def test_scene_json_is_a_list():
    r = dlac("solve", "--scene", str(SCENE_DIR / "figure11.toml"), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert [len(o["solutions"]) for o in out] == [7, 3, 2]


def test_table_output():
    r = dlac("solve", "--scene", str(SCENE_DIR / "figure8.toml"))
    assert r.returncode == 0 and "C-shaped" in r.stdout and "chosen" in r.stdout


@pytest.mark.parametrize("args,needle", [
    (["--alpha", "nan", "--N", "10", "--theta0", "10", "--theta1", "-10"], "finite"),
    (["--alpha", "-0.5", "--N", "10", "--theta0", "inf", "--theta1", "-10"], "finite"),
    (["--alpha", "-0.5", "--N", "1", "--theta0", "10", "--theta1", "-10"], "N must be"),
    (["--alpha", "-0.5", "--N", "10", "--theta0", "10", "--theta1", "-10", "--end", "0,0"], "coincide"),
    # 0 <= alpha <= 1: no two-sided S-dLAC fills the paper's empty S family (docs/two_sided_s.md)
    (["--alpha", "0.5", "--N", "39", "--theta0", "30", "--theta1", "30"], "kappa (82) vanish"),
    (["--alpha", "0.5", "--N", "8", "--theta0", "60", "--theta1", "45"], "(86) needs N"),
    (["--alpha", "-0.5", "--N", "10", "--theta0", "0", "--theta1", "-30"], "along the chord"),
    (["--alpha", "-0.5", "--N", "10", "--theta0", "10"], "missing --theta1"),
    (["--alpha", "x", "--N", "10", "--theta0", "10", "--theta1", "-10"], "--alpha must be"),
    (["--alpha", "-0.5", "--N", "10", "--theta0", "10", "--theta1", "-10", "--start", "1"], "--start must be"),
    (["--bogus"], "unrecognized arguments"),
    (["--scene", "does/not/exist.toml"], "cannot read scene"),
])
def test_bad_input_one_line_exit_2(args, needle):
    r = dlac("solve", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dlac: error:"), r.stderr
    assert needle in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""


@pytest.mark.parametrize("body,needle", [
    ("[defaults]\nalpha = -0.5\nN = 10\ntheta0 = 10\ntheta1 = -10\ncolour = 1\n", "unknown key 'colour'"),
    ("[defaults]\nalpha = -0.5\nN = 10\ntheta0 = 10\n[[problem]]\nname='a'\n", "missing key 'theta1'"),
    ("[defaults\n", "not valid TOML"),
    ("angles = 'grads'\n[[problem]]\nalpha=1\n", "'angles'"),
    ("[defaults]\nalpha = 'abc'\nN = 10\ntheta0 = 10\ntheta1 = -10\n", "'alpha' must be"),
    ("[sweep]\nbeta = [1]\n", "unknown sweep key 'beta'"),
])
def test_bad_scene_names_key_and_file(tmp_path, body, needle):
    f = tmp_path / "bad.toml"
    f.write_text(body)
    r = dlac("solve", "--scene", str(f))
    assert r.returncode == 2
    line = r.stderr.strip()
    assert "\n" not in line and needle in line and str(f) in line, line
