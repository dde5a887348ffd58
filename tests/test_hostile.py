"""Hostile input, command line and API: a clear one-line error (exit 2) or a clean success.

Every CLI case runs `explorer.cli.main` in this process (a subprocess only where a process must
die) and asserts: the exit code; on an error exactly one stderr line `dlac: error: ...`; no
traceback, no Python warning, and no file left behind (the test's folder holds afterwards what
it held before, plus the outputs of a successful run).  Categories:

    numbers    NaN / inf, N < 2 or beyond 32 bits, coinciding points, chords beyond float64; numbers
               beyond float64 / int64 ("1e400", 400 and 5001 digits, N = 2^63), nesting 20 and 600
               deep, 10 MB strings (quoted at most ~80 characters), [[curve]] c = 1e308 / inf / nan
    resources  requests whose memory or work cannot fit (the estimate of explorer.pipeline.limits),
               scenes beyond --max-problems, bad --max-memory / --max-work / --max-problems
    internal   inputs that used to end in an internal error: the map at alpha = 1, the comb of
               chords of 1e-300 and 1e300, folders as outputs, uncreatable outputs, --timeout nan,
               a failing distributed chunk, the flow at alpha = 1
    leftovers  stale temporary files, a killed resumable sweep, bad schedulers, missing parents
    noise      alpha = 1 + 1e-9 without warnings, the flow of a 1e300 chord, one prefix per
               scene error, bench --backends ','
    api        the API raises DLACError (BackendError is one) for bad values and types; N = 39.0;
               a straight problem in a batch gets its own status
    outputs    an output that is the input (by name, symbolic or hard link) is refused and the input
               left as it was; names too long, a full disk (a plain sweep leaves nothing, --resume
               keeps its parts), read-only folders: one line
    locks      a second writer of an output is refused naming the holder's pid, --wait waits, the
               lock of a holder killed with kill -9 is taken over
    earlier    malformed scenes, unknown backends, missing folders, bad flags
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import explorer
from explorer import DLACError, G1Problem, InputError, LimitError, OutputError
from explorer.cli import main
from kernels import BackendError
from support import killed_after_parts

ROOT = Path(__file__).resolve().parent.parent


SCENES = {
    "c": "[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = -30\n[[problem]]\nname = \"c\"\n",
    "s": "[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\nname = \"s\"\n",
    "s_alpha1": "[defaults]\nalpha = 1\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "c_alpha1": "[defaults]\nalpha = 1\nN = 20\ntheta0 = 60\ntheta1 = -30\n[[problem]]\n",
    "tiny": "[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = -30\nend = [1e-300, 0]\n[[problem]]\n",
    "huge": "[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = -30\nend = [1e300, 0]\n[[problem]]\n",
    "c_1e6": "[defaults]\nalpha = 1e6\nN = 39\ntheta0 = 60\ntheta1 = -30\n[[problem]]\n",
    "sweep12": "[defaults]\nalpha = -0.5\nN = 12\n[sweep]\ntheta0 = [30, 60]\ntheta1 = [20, 40, -30, -50, 10, 70]\n",
    "sweep1e10": ("[defaults]\nalpha = -0.5\nN = 20\n[sweep]\ntheta0 = { start = 5, stop = 80, num = 1e5 }\n"
                  "theta1 = { start = 5, stop = 80, num = 1e5 }\n"),
    "grid1e8": ("[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n"
                "[candidates]\ndelta = { start = 1e-3, stop = 1e3, num = 1e8 }\n"),
    "grid1e6": ("[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n"
                "[candidates]\ndelta = { start = 1e-3, stop = 1e3, num = 1e6 }\n"),
    "alpha_nan": "[defaults]\nalpha = nan\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "theta_inf": "[defaults]\nalpha = -0.5\nN = 20\ntheta0 = inf\ntheta1 = 30\n[[problem]]\n",
    "N1": "[defaults]\nalpha = -0.5\nN = 1\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "N_half": "[defaults]\nalpha = -0.5\nN = 39.5\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "N_bool": "[defaults]\nalpha = -0.5\nN = true\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "N_big": "[defaults]\nalpha = -0.5\nN = 1e12\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "same_points": "[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = 30\nend = [0, 0]\n[[problem]]\n",
    "not_toml": "this is = = not toml\n",
    "unknown_key": "[defaults]\nalpha = -1\nN = 10\ntheta0 = 30\ntheta1 = 20\nbogus = 3\n",
    "missing_key": "[[problem]]\nalpha = -1\nN = 10\ntheta0 = 30\n",
    "bad_alpha": "[defaults]\nalpha = \"x\"\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "bad_angles": "angles = \"grads\"\n[[problem]]\nalpha = -1\nN = 10\ntheta0 = 30\ntheta1 = 20\n",
    "problem_not_table": "problem = 5\n",
    "sweep_num0": "[defaults]\nalpha = -1\nN = 10\ntheta0 = 30\n[sweep]\ntheta1 = { start = 1, stop = 2, num = 0 }\n",
    "sweep_num_frac": "[defaults]\nalpha = -1\nN = 10\ntheta0 = 30\n[sweep]\ntheta1 = { start = 1, stop = 2, num = 1.5 }\n",
    "delta_negative": ("[defaults]\nalpha = -1\nN = 10\ntheta0 = 30\ntheta1 = 20\n[[problem]]\n"
                       "[candidates]\ndelta = [1.0, -2.0]\n"),
    "empty": "title = \"nothing\"\n",
    "sweep_bad_key": "[defaults]\nalpha = -1\nN = 10\ntheta0 = 30\ntheta1 = 20\n[sweep]\nbeta = [1, 2]\n",
    # numbers beyond what a float64 or an int64 holds, depth, length (issue 28)
    "alpha_1e400": "[defaults]\nalpha = \"1e400\"\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "alpha_400_digits": f"[defaults]\nalpha = {'1' * 400}\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "theta_400_digits": f"[defaults]\nalpha = -0.5\nN = 20\ntheta0 = {'9' * 400}\ntheta1 = 30\n[[problem]]\n",
    "N_1e300": "[defaults]\nalpha = -0.5\nN = 1e300\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "N_minus_1e308": "[defaults]\nalpha = -0.5\nN = -1e308\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "N_10e29": f"[defaults]\nalpha = -0.5\nN = {10**29}\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "N_2p63": f"[defaults]\nalpha = -0.5\nN = {2**63}\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "literal_5001": f"[defaults]\nalpha = {'1' * 5001}\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "depth_600": "x = " + "[" * 600 + "]" * 600 + "\n",
    "depth_20": "[defaults]\nalpha = " + "[" * 20 + "1" + "]" * 20 + "\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "title_5000": f"title = \"{'t' * 5000}\"\n[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n",
    "dqac_c_1e308": "[[curve]]\nkind = \"dqac\"\nalpha = -1\nc = 1e308\nu0 = 0.5\ntheta = [0, \"domain\"]\nkappa = 3\n",
    "dqac_c_inf": "[[curve]]\nkind = \"dqac\"\nalpha = -1\nc = inf\nu0 = 0.5\ntheta = [0, \"domain\"]\nkappa = 3\n",
    "dqac_c_nan": "[[curve]]\nkind = \"dqac\"\nalpha = -1\nc = nan\nu0 = 0.5\ntheta = [0, \"domain\"]\nkappa = 3\n",
    "qac_fast": "[[curve]]\nkind = \"qac\"\nalpha = 1.5\nc = 1e308\nu0 = 0.5\ntheta = [0, \"domain\"]\nsamples = 20\n",
    "sweep_start_inf": "[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\n[sweep]\ntheta1 = { start = -inf, stop = inf, num = 3 }\n",
    "sweep_step_overflow": ("[defaults]\nalpha = -0.5\nN = 20\ntheta0 = 60\n[sweep]\n"
                            "theta1 = { start = -1e308, stop = 1e308, num = 3 }\n"),
    "sweep_1e12": ("[defaults]\nalpha = -0.5\nN = 20\n[sweep]\ntheta0 = { start = 5, stop = 80, num = 1e6 }\n"
                   "theta1 = { start = 5, stop = 80, num = 1e6 }\n"),
    "plan_N_2p31": "[defaults]\nalpha = -0.5\nN = 2147483647\ntheta0 = 60\n[sweep]\ntheta1 = [30, 40, 50]\n",
    "N_1e7_c": "[defaults]\nalpha = -0.5\nN = 10000000\ntheta0 = 60\ntheta1 = -30\n[[problem]]\n",
    "straight_in_batch": ("[defaults]\nalpha = -0.5\nN = 20\n[[problem]]\nname = \"straight\"\ntheta0 = 0\ntheta1 = 0\n"
                          "[[problem]]\nname = \"s\"\ntheta0 = 60\ntheta1 = 30\n"),
}
LONG = "x" * 5000                         # a file name beyond NAME_MAX (ENAMETOOLONG)

EGL_NOISE = ("libEGL warning",)           # the GL driver's own lines, not the program's


def snapshot(root: Path) -> set[str]:
    out = set()
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            out.add(os.path.relpath(os.path.join(dirpath, name), root))
    return out


def stderr_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(EGL_NOISE)]


@pytest.fixture
def ws(tmp_path, monkeypatch):
    """A folder with the scenes (in/NAME.toml), an out/ folder, a file and a folder named like
    outputs, and the working directory there."""
    (tmp_path / "in").mkdir()
    for name, text in SCENES.items():
        (tmp_path / "in" / f"{name}.toml").write_text(text)
    (tmp_path / "in" / "binary.toml").write_bytes(b"\xff\xfe\x00garbage")
    for name in ("scene.png", "k.candidates.parquet", "summary.json"):     # scenes named like outputs
        (tmp_path / "in" / name).write_text(SCENES["s"] if name != "summary.json" else SCENES["c"])
    os.symlink(tmp_path / "in" / "s.toml", tmp_path / "in" / "link.toml")
    os.link(tmp_path / "in" / "s.toml", tmp_path / "in" / "hard.toml")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "folder.png").mkdir()
    (tmp_path / "out" / "folder.parquet").mkdir()
    (tmp_path / "out" / "afile").write_text("x")
    os.symlink(tmp_path / "nowhere" / "x", tmp_path / "out" / "dangling")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def fill(argv, ws: Path) -> list[str]:
    return [a.replace("{in}", str(ws / "in")).replace("{out}", str(ws / "out")).replace("{ws}", str(ws))
            for a in argv]


def run_cli(argv, capfd):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = main(argv)
    out, err = capfd.readouterr()
    return rc, out, err, [str(w.message) for w in caught]


def check_error(argv, ws, capfd, needle=None):
    """Exit 2, one line `dlac: error: ...` (containing needle), no traceback, no warning, no file."""
    before = snapshot(ws)
    rc, out, err, caught = run_cli(fill(argv, ws), capfd)
    lines = stderr_lines(err)
    assert rc == 2, (rc, err)
    assert len(lines) == 1 and lines[0].startswith("dlac: error: "), err
    assert "Traceback" not in err + out and "internal error" not in err
    assert not caught, caught
    assert snapshot(ws) == before, snapshot(ws) ^ before
    if needle:
        assert needle in lines[0], lines[0]
    return lines[0]


def check_success(argv, ws, capfd, outputs):
    """Exit 0, nothing on stderr, no warning, and exactly the expected outputs added."""
    before = snapshot(ws)
    rc, out, err, caught = run_cli(fill(argv, ws), capfd)
    assert rc == 0, err
    assert not stderr_lines(err), err
    assert not caught, caught
    assert snapshot(ws) - before == set(outputs), snapshot(ws) ^ before
    assert before <= snapshot(ws)


C = ["solve", "--theta0", "60", "--theta1", "-30"]
S = ["solve", "--theta0", "60", "--theta1", "30"]
MEM = ["--max-memory", "4G"]                   # machine-independent refusals

# (category, id, argv, needle): each must be a one-line error, exit 2, nothing left
ERRORS = [
    # numbers
    ("numbers", "alpha_nan", S + ["--alpha", "nan", "--N", "20"], "alpha must be a finite number"),
    ("numbers", "alpha_inf", S + ["--alpha", "inf", "--N", "20"], "alpha must be a finite number"),
    ("numbers", "alpha_minus_inf", S + ["--alpha", "-inf", "--N", "20"], "alpha"),
    ("numbers", "theta0_nan", ["solve", "--theta0", "nan", "--theta1", "30", "--alpha", "-1", "--N", "20"], "theta0"),
    ("numbers", "theta1_inf", ["solve", "--theta0", "60", "--theta1", "inf", "--alpha", "-1", "--N", "20"], "theta1"),
    ("numbers", "start_nan", S + ["--alpha", "-1", "--N", "20", "--start", "nan,0"], "x0"),
    ("numbers", "end_inf", S + ["--alpha", "-1", "--N", "20", "--end", "inf,0"], "x1"),
    ("numbers", "N_1", S + ["--alpha", "-1", "--N", "1"], "N must be an integer >= 2"),
    ("numbers", "N_0", S + ["--alpha", "-1", "--N", "0"], "N must be an integer >= 2"),
    ("numbers", "N_negative", S + ["--alpha", "-1", "--N=-5"], "N must be an integer >= 2"),
    ("numbers", "N_beyond_32_bits", S + ["--alpha", "-1", "--N", "3000000000"], "at most 2147483647"),
    ("numbers", "N_fraction", S + ["--alpha", "-1", "--N", "39.5"], "--N"),
    ("numbers", "same_points", S + ["--alpha", "-1", "--N", "20", "--start", "1,1", "--end", "1,1"], "coincide"),
    ("numbers", "chord_overflow", S + ["--alpha", "-1", "--N", "20", "--start=-1e308,0", "--end", "1e308,0"],
     "longer than float64"),
    ("numbers", "alpha_1_over_0", S + ["--alpha", "1/0", "--N", "20"], "--alpha must be a number"),
    ("numbers", "alpha_text", S + ["--alpha", "abc", "--N", "20"], "--alpha must be a number"),
    ("numbers", "point_3d", S + ["--alpha", "-1", "--N", "20", "--start", "1,2,3"], "--start must be X,Y"),
    ("numbers", "straight", ["solve", "--theta0", "0", "--theta1", "0", "--alpha", "-1", "--N", "20"], "straight"),
    ("numbers", "scene_alpha_nan", ["solve", "--scene", "{in}/alpha_nan.toml"], "'alpha' must be a finite number"),
    ("numbers", "scene_theta_inf", ["solve", "--scene", "{in}/theta_inf.toml"], "'theta0' must be a finite number"),
    ("numbers", "scene_N_1", ["solve", "--scene", "{in}/N1.toml"], "'N' must be an integer >= 2"),
    ("numbers", "scene_N_fraction", ["solve", "--scene", "{in}/N_half.toml"], "'N' must be an integer"),
    ("numbers", "scene_N_bool", ["solve", "--scene", "{in}/N_bool.toml"], "'N' must be an integer"),
    ("numbers", "scene_N_1e12", ["solve", "--scene", "{in}/N_big.toml"], "at most 2147483647"),
    ("numbers", "scene_same_points", ["solve", "--scene", "{in}/same_points.toml"], "coincide"),
    # resources
    ("resources", "c_alpha_1e6", C + ["--alpha", "1e6", "--N", "39"] + MEM, "bracketing grid of (72)"),
    ("resources", "c_alpha_1e5", C + ["--alpha", "1e5", "--N", "39"] + MEM, "--max-memory"),
    ("resources", "c_alpha_1e4_1G", C + ["--alpha", "1e4", "--N", "39", "--max-memory", "1G"], "--max-memory 1 GiB"),
    ("resources", "c_alpha_1e308_default", C + ["--alpha", "1e308", "--N", "39"], "unbounded memory"),
    ("resources", "c_alpha_minus_1e300", C + ["--alpha=-1e300", "--N", "39"], "TiB of memory"),
    ("resources", "s_N_1e7", S + ["--alpha", "-2/3", "--N", "10000000"] + MEM, "members of 10000002 vertices"),
    ("resources", "s_N_1e9", S + ["--alpha", "-2/3", "--N", "1000000000"], "--max-memory"),
    ("resources", "work_limit", S + ["--alpha", "-2/3", "--N", "39", "--max-work", "1000"], "--max-work 1e+03"),
    ("resources", "sweep_1e10_problems", ["sweep", "{in}/sweep1e10.toml", "-o", "{out}/x.parquet", "--backend", "numpy"],
     "--max-problems"),
    ("resources", "max_problems_10", ["sweep", "{in}/sweep12.toml", "-o", "{out}/x.parquet", "--backend", "numpy",
                                      "--max-problems", "10"], "more than 10"),
    ("resources", "grid_num_1e8", ["sweep", "{in}/grid1e8.toml", "-o", "{out}/x.parquet", "--candidates",
                                   "--backend", "numpy"], "delta.num"),
    ("resources", "grid_num_1e6", ["sweep", "{in}/grid1e6.toml", "-o", "{out}/x.parquet", "--candidates",
                                   "--backend", "numpy", "--max-memory", "2G"], "the raw grid"),
    ("resources", "sweep_c_1e6", ["sweep", "{in}/c_1e6.toml", "-o", "{out}/x.parquet", "--backend", "numpy"] + MEM,
     "bracketing grid"),
    ("resources", "resume_c_1e6", ["sweep", "{in}/c_1e6.toml", "-o", "{out}/x.parquet", "--backend", "numpy",
                                   "--resume"] + MEM, "bracketing grid"),
    ("resources", "plan_c_1e6", ["sweep", "{in}/c_1e6.toml", "-o", "{out}/d", "--backend", "numpy", "--plan"] + MEM,
     "bracketing grid"),
    ("resources", "render_c_1e6", ["render", "{in}/c_1e6.toml", "-o", "{out}/x.png"] + MEM, "bracketing grid"),
    ("resources", "export_c_1e6", ["export", "{in}/c_1e6.toml", "--format", "svg", "-o", "{out}/x.svg"] + MEM,
     "bracketing grid"),
    ("resources", "flow_c_1e6", ["flow", "{in}/c_1e6.toml", "--steps", "2", "-o", "{out}/f"] + MEM, "bracketing grid"),
    ("resources", "flow_1e8_steps", ["flow", "{in}/c.toml", "--steps", "100000000", "-o", "{out}/f"] + MEM,
     "over 100000000 steps"),
    ("internal", "flow_sigma_1e300", ["flow", "{in}/c.toml", "--steps", "3", "--sigma", "1e300", "-o", "{out}/f"],
     "smaller sigma"),
    ("resources", "max_memory_text", S + ["--alpha", "-1", "--N", "20", "--max-memory", "lots"], "--max-memory"),
    ("resources", "max_memory_zero", S + ["--alpha", "-1", "--N", "20", "--max-memory", "0"], "--max-memory"),
    ("resources", "max_memory_nan", S + ["--alpha", "-1", "--N", "20", "--max-memory", "nan"], "--max-memory"),
    ("resources", "max_memory_unit", S + ["--alpha", "-1", "--N", "20", "--max-memory", "5Q"], "--max-memory"),
    ("resources", "max_work_zero", S + ["--alpha", "-1", "--N", "20", "--max-work", "0"], "--max-work"),
    ("resources", "max_work_inf", S + ["--alpha", "-1", "--N", "20", "--max-work", "inf"], "--max-work"),
    ("resources", "max_problems_text", ["solve", "--scene", "{in}/s.toml", "--max-problems", "many"],
     "--max-problems"),
    # internal errors before
    ("internal", "export_to_folder", ["export", "{in}/s.toml", "--format", "svg", "-o", "{out}"], "it is a folder"),
    ("internal", "render_to_folder", ["render", "{in}/s.toml", "-o", "{out}/folder.png"], "it is a folder"),
    ("internal", "solve_to_folder", S + ["--alpha", "-1", "--N", "20", "-o", "{out}"], "it is a folder"),
    ("internal", "solve_render_to_folder", S + ["--alpha", "-1", "--N", "20", "--render", "{out}/folder.png"],
     "it is a folder"),
    ("internal", "sweep_to_folder", ["sweep", "{in}/s.toml", "-o", "{out}/folder.parquet", "--backend", "numpy"],
     "it is a folder"),
    ("internal", "flow_to_file", ["flow", "{in}/c.toml", "--steps", "2", "-o", "{out}/afile"], "not a folder"),
    ("internal", "flow_to_dangling_link", ["flow", "{in}/c.toml", "--steps", "2", "-o", "{out}/dangling"],
     "dangling"),
    ("internal", "timeout_nan", ["sweep", "{in}/s.toml", "-o", "{out}/d", "--distributed", "--timeout", "nan"],
     "--timeout"),
    ("internal", "timeout_negative", ["sweep", "{in}/s.toml", "-o", "{out}/d", "--distributed", "--timeout=-1"],
     "--timeout"),
    ("internal", "timeout_inf", ["sweep", "{in}/s.toml", "-o", "{out}/d", "--distributed", "--timeout", "inf"],
     "--timeout"),
    ("internal", "chunk_segments_nan", ["sweep", "{in}/s.toml", "-o", "{out}/d", "--plan", "--chunk-segments", "nan"],
     "--chunk-segments"),
    ("internal", "resume_distributed", ["sweep", "{in}/s.toml", "-o", "{out}/d", "--distributed", "--resume"],
     "--resume"),
    # left behind
    ("leftovers", "distributed_missing_parent", ["sweep", "{in}/s.toml", "-o", "{ws}/no/such/d", "--distributed"],
     "does not exist"),
    ("leftovers", "distributed_to_file", ["sweep", "{in}/s.toml", "-o", "{out}/afile", "--distributed"],
     "not a folder"),
    ("leftovers", "scheduler_without_distributed", ["sweep", "{in}/s.toml", "-o", "{out}/x.parquet",
                                                    "--scheduler", "tcp://127.0.0.1:9"], "--scheduler needs"),
    # noise and wrong words
    ("noise", "bench_backends_comma", ["bench", "--backends", ","], "at least one backend"),
    ("noise", "bench_backends_empty", ["bench", "--backends", ""], "at least one backend"),
    ("noise", "bench_budget_nan", ["bench", "--backends", "numpy", "--budget", "nan"], "--budget"),
    # earlier categories: malformed scenes, unknown backends, missing folders, flags
    ("earlier", "scene_missing", ["solve", "--scene", "{in}/nonesuch.toml"], "cannot read scene"),
    ("earlier", "scene_is_folder", ["solve", "--scene", "{out}"], "scene"),
    ("earlier", "scene_not_toml", ["solve", "--scene", "{in}/not_toml.toml"], "not valid TOML"),
    ("earlier", "scene_binary", ["solve", "--scene", "{in}/binary.toml"], "not valid TOML"),
    ("earlier", "scene_unknown_key", ["solve", "--scene", "{in}/unknown_key.toml"], "unknown key"),
    ("earlier", "scene_missing_key", ["solve", "--scene", "{in}/missing_key.toml"], "missing key 'theta1'"),
    ("earlier", "scene_bad_angles", ["solve", "--scene", "{in}/bad_angles.toml"], "'angles'"),
    ("earlier", "scene_problem_not_table", ["solve", "--scene", "{in}/problem_not_table.toml"], "array of tables"),
    ("earlier", "scene_sweep_num_0", ["sweep", "{in}/sweep_num0.toml", "-o", "{out}/x.parquet"], "positive integer"),
    ("earlier", "scene_sweep_num_frac", ["sweep", "{in}/sweep_num_frac.toml", "-o", "{out}/x.parquet"],
     "positive integer"),
    ("earlier", "scene_delta_negative", ["sweep", "{in}/delta_negative.toml", "-o", "{out}/x.parquet", "--candidates"],
     "delta"),
    ("earlier", "scene_empty", ["render", "{in}/empty.toml", "-o", "{out}/x.png"], "no problem"),
    ("earlier", "scene_sweep_bad_key", ["sweep", "{in}/sweep_bad_key.toml", "-o", "{out}/x.parquet"], "sweep key"),
    ("earlier", "backend_unknown", S + ["--alpha", "-1", "--N", "20", "--backend", "nonesuch"], "unknown backend"),
    ("earlier", "backend_no_device", S + ["--alpha", "-1", "--N", "20", "--backend", "opencl:zz:9"], "available"),
    ("earlier", "backend_no_cuda", S + ["--alpha", "-1", "--N", "20", "--backend", "warp:cuda:99"], "available"),
    ("earlier", "backend_empty", S + ["--alpha", "-1", "--N", "20", "--backend", ""], "unknown backend"),
    ("earlier", "sweep_backend_unknown", ["sweep", "{in}/s.toml", "-o", "{out}/x.parquet", "--backend", "nonesuch"],
     "unknown backend"),
    ("earlier", "solve_missing_folder", S + ["--alpha", "-1", "--N", "20", "-o", "{ws}/no/x.json"], "does not exist"),
    ("earlier", "render_missing_folder", ["render", "{in}/s.toml", "-o", "{ws}/no/x.png"], "does not exist"),
    ("earlier", "export_missing_folder", ["export", "{in}/s.toml", "--format", "svg", "-o", "{ws}/no/x.svg"],
     "does not exist"),
    ("earlier", "sweep_missing_folder", ["sweep", "{in}/s.toml", "-o", "{ws}/no/x.parquet"], "does not exist"),
    ("earlier", "flow_missing_folder", ["flow", "{in}/c.toml", "--steps", "2", "-o", "{ws}/no/a/b"], "does not exist"),
    ("earlier", "view_missing_save_dir", ["view", "{in}/s.toml", "--save-dir", "{ws}/no"], "no such folder"),
    ("earlier", "missing_flags", ["solve", "--alpha", "-1"], "missing --N"),
    ("earlier", "unknown_flag", ["solve", "--bogus"], "unrecognized arguments"),
    ("earlier", "unknown_command", ["frobnicate"], "invalid choice"),
    ("earlier", "render_not_png", ["render", "{in}/s.toml", "-o", "{out}/x.jpg"], "must end with .png"),
    ("earlier", "size_bad", ["render", "{in}/s.toml", "-o", "{out}/x.png", "--size", "10x10"], "--size"),
    ("earlier", "flow_negative_steps", ["flow", "{in}/c.toml", "--steps=-1", "-o", "{out}/f"], "--steps"),
    # issue 28: numbers beyond float64 / int64, depth, length; [[curve]] parameters
    ("numbers", "scene_alpha_1e400", ["solve", "--scene", "{in}/alpha_1e400.toml"], "'alpha' = '1e400' is beyond the float64"),
    ("numbers", "scene_alpha_400_digits", ["solve", "--scene", "{in}/alpha_400_digits.toml"], "integer of about 399 digits"),
    ("numbers", "scene_theta_400_digits", ["render", "{in}/theta_400_digits.toml", "-o", "{out}/x.png"],
     "'theta0' = an integer of about 400 digits is beyond the float64 range"),
    ("numbers", "scene_N_1e300", ["solve", "--scene", "{in}/N_1e300.toml"], "at most 2147483647"),
    ("numbers", "scene_N_minus_1e308", ["sweep", "{in}/N_minus_1e308.toml", "-o", "{out}/x.parquet"], "'N' must be an integer >= 2"),
    ("numbers", "scene_N_10e29", ["solve", "--scene", "{in}/N_10e29.toml"], f"got {10**29}"),
    ("numbers", "scene_N_2p63", ["solve", "--scene", "{in}/N_2p63.toml"], "got 9223372036854775808"),
    ("numbers", "scene_literal_5001_digits", ["solve", "--scene", "{in}/literal_5001.toml"], "4300 digits"),
    ("numbers", "scene_depth_600", ["solve", "--scene", "{in}/depth_600.toml"], "nested too deep"),
    ("numbers", "scene_depth_20", ["export", "{in}/depth_20.toml", "--format", "json"], "nested more than 16 deep"),
    ("numbers", "scene_title_5000", ["render", "{in}/title_5000.toml", "-o", "{out}/x.png"], "at most 1,000 characters"),
    ("numbers", "dqac_c_1e308", ["render", "{in}/dqac_c_1e308.toml", "-o", "{out}/x.png"], "beyond the float64 range"),
    ("numbers", "dqac_c_inf", ["export", "{in}/dqac_c_inf.toml", "--format", "json"], "'c' must be a finite number"),
    ("numbers", "dqac_c_nan", ["flow", "{in}/dqac_c_nan.toml", "--steps", "2", "-o", "{out}/f"], "'c' must be a finite"),
    ("noise", "sweep_start_inf", ["sweep", "{in}/sweep_start_inf.toml", "-o", "{out}/x.parquet", "--backend", "numpy"],
     "'theta1.start' must be a finite number"),
    ("noise", "sweep_step_overflow", ["sweep", "{in}/sweep_step_overflow.toml", "-o", "{out}/x.parquet"],
     "beyond the float64 range"),
    ("noise", "plan_N_2p31", ["sweep", "{in}/plan_N_2p31.toml", "-o", "{out}/d", "--plan"] + MEM, "--max-memory 4 GiB"),
    ("numbers", "flag_alpha_1e400", S + ["--alpha", "1e400", "--N", "20"], "--alpha = '1e400' is beyond the float64"),
    ("numbers", "flag_alpha_400_digits", S + ["--alpha", "1" * 400, "--N", "20"], "beyond the float64 range"),
    ("numbers", "flag_alpha_fraction_overflow", S + ["--alpha", "1" * 400 + "/3", "--N", "20"], "beyond the float64"),
    ("numbers", "flag_alpha_100k_characters", S + ["--alpha", "x" * 100000, "--N", "20"], "a string of 100,000"),
    ("numbers", "flag_N_1e300", S + ["--alpha", "-1", "--N", "1e300"], "an integer of about 300 digits"),
    ("numbers", "flag_N_2p63", S + ["--alpha", "-1", "--N", "9223372036854775808"], "got 9223372036854775808"),
    ("numbers", "flag_N_5000_digits", S + ["--alpha", "-1", "--N", "9" * 5000], "at most 1000 characters"),
    ("numbers", "flag_theta_1e400", ["solve", "--theta0", "1e400", "--theta1", "30", "--alpha", "-1", "--N", "20"],
     "beyond the float64 range"),
    ("numbers", "flag_steps_5000_digits", ["flow", "{in}/c.toml", "--steps", "9" * 5000, "-o", "{out}/f"],
     "(5,002 characters)"),
    ("resources", "max_problems_1e13", ["sweep", "{in}/sweep_1e12.toml", "-o", "{out}/x.parquet", "--backend", "numpy",
                                        "--max-problems", "1e13"] + MEM,
     "expands to 1,000,000,000,000 problems, about 226 TiB of memory before solving, more than --max-memory 4 GiB"),
    ("resources", "max_problems_1e13_default", ["solve", "--scene", "{in}/sweep_1e12.toml", "--max-problems", "1e13"],
     "of this machine's"),
    # issue 28: an output onto an input; names too long
    ("outputs", "solve_onto_scene", ["solve", "--scene", "{in}/s.toml", "--json", "-o", "{in}/s.toml"], "it is the input"),
    ("outputs", "export_svg_onto_scene", ["export", "{in}/s.toml", "--format", "svg", "-o", "{in}/s.toml"], "it is the input"),
    ("outputs", "export_json_onto_scene", ["export", "{in}/s.toml", "--format", "json", "-o", "{in}/s.toml"],
     "it is the input"),
    ("outputs", "sweep_onto_scene", ["sweep", "{in}/s.toml", "-o", "{in}/s.toml", "--backend", "numpy"], "it is the input"),
    ("outputs", "sweep_onto_scene_relative", ["sweep", "in/s.toml", "-o", "{ws}/in/../in/s.toml"], "it is the input"),
    ("outputs", "flow_onto_scene", ["flow", "{in}/summary.json", "--steps", "2", "-o", "{in}"], "overwrite the input"),
    ("outputs", "render_onto_scene", ["render", "{in}/scene.png", "-o", "{in}/scene.png"], "it is the input"),
    ("outputs", "solve_render_onto_scene", ["solve", "--scene", "{in}/scene.png", "--render", "{in}/scene.png"],
     "it is the input"),
    ("outputs", "sweep_candidates_onto_scene", ["sweep", "{in}/k.candidates.parquet", "-o", "{in}/k.parquet",
                                                "--candidates", "--backend", "numpy"], "it is the input"),
    ("outputs", "solve_onto_scene_symlink", ["solve", "--scene", "{in}/s.toml", "-o", "{in}/link.toml"], "it is the input"),
    ("outputs", "export_onto_scene_hardlink", ["export", "{in}/s.toml", "--format", "csv", "-o", "{in}/hard.toml"],
     "it is the input"),
    ("outputs", "solve_name_too_long", S + ["--alpha", "-1", "--N", "20", "-o", "{out}/" + LONG + ".json"],
     "File name too long"),
    ("outputs", "sweep_name_too_long", ["sweep", "{in}/s.toml", "-o", "{out}/" + LONG + ".parquet", "--backend", "numpy"],
     "File name too long"),
    ("outputs", "render_name_too_long", ["render", "{in}/s.toml", "-o", "{out}/" + LONG + ".png"], "File name too long"),
    ("outputs", "export_name_too_long", ["export", "{in}/s.toml", "--format", "svg", "-o", "{out}/" + LONG],
     "File name too long"),
    ("outputs", "flow_name_too_long", ["flow", "{in}/c.toml", "--steps", "2", "-o", "{out}/" + LONG], "too long"),
]
if Path("/proc").is_dir():
    ERRORS.append(("internal", "flow_uncreatable", ["flow", "{in}/c.toml", "--steps", "2", "-o", "/proc/dlac-flow-out"],
                   "cannot create"))


@pytest.mark.parametrize("category,argv,needle", [pytest.param(c, a, n, id=f"{c}-{i}") for c, i, a, n in ERRORS])
def test_cli_error(category, argv, needle, ws, capfd):
    check_error(argv, ws, capfd, needle)


# (category, id, argv, outputs): exit 0, silent stderr, no warning, exactly these files added
SUCCESSES = [
    ("internal", "render_map_alpha1_s", ["render", "{in}/s_alpha1.toml", "-o", "{out}/m.png", "--map",
                                         "--size", "640x400"], {"out/m.png"}),
    ("internal", "render_map_alpha1_c", ["render", "{in}/c_alpha1.toml", "-o", "{out}/m.png", "--map",
                                         "--size", "640x400"], {"out/m.png"}),
    ("internal", "render_comb_1e-300", ["render", "{in}/tiny.toml", "-o", "{out}/t.png", "--comb", "--map",
                                        "--size", "640x400"], {"out/t.png"}),
    ("internal", "render_comb_1e300", ["render", "{in}/huge.toml", "-o", "{out}/h.png", "--comb", "--map",
                                       "--size", "640x400"], {"out/h.png"}),
    ("internal", "flow_alpha1", ["flow", "{in}/c_alpha1.toml", "--steps", "3", "-o", "{out}/f"],
     {"out/f", "out/f/flow.csv", "out/f/summary.json"} | {f"out/f/frame_{m:04d}.json" for m in range(4)}),
    ("noise", "alpha_1_plus_1e-9", C + ["--alpha", "1.000000001", "--N", "39"], set()),
    ("noise", "alpha_1_minus_1e-9", S + ["--alpha", "0.999999999", "--N", "39"], set()),
    ("noise", "flow_1e300", ["flow", "{in}/huge.toml", "--steps", "3", "-o", "{out}/f"],
     {"out/f", "out/f/flow.csv", "out/f/summary.json"} | {f"out/f/frame_{m:04d}.json" for m in range(4)}),
    ("noise", "flow_1e-300", ["flow", "{in}/tiny.toml", "--steps", "3", "-o", "{out}/f"],
     {"out/f", "out/f/flow.csv", "out/f/summary.json"} | {f"out/f/frame_{m:04d}.json" for m in range(4)}),
    ("internal", "choose_limit_1e300", S + ["--alpha", "-0.5", "--N", "39", "--choose", "limit", "--end", "1e300,0"],
     set()),
    ("internal", "choose_limit_1e-300", S + ["--alpha", "-0.5", "--N", "39", "--choose", "limit", "--end", "1e-300,0"],
     set()),
    ("numbers", "N_39_scene_float", ["solve", "--scene", "{in}/s.toml", "--json", "-o", "{out}/s.json"],
     {"out/s.json"}),
    ("noise", "plan_N_2p31_fits", ["sweep", "{in}/plan_N_2p31.toml", "-o", "{out}/d", "--plan", "--max-memory", "1000T",
                                   "--max-work", "1e30"], set()),
    ("numbers", "qac_c_1e308_fast", ["export", "{in}/qac_fast.toml", "--format", "json", "-o", "{out}/q.json"],
     {"out/q.json"}),
    ("api", "straight_in_batch", ["solve", "--scene", "{in}/straight_in_batch.toml", "--json", "-o", "{out}/s.json"],
     {"out/s.json"}),
    ("outputs", "wait_without_holder", ["sweep", "{in}/s.toml", "-o", "{out}/w.parquet", "--backend", "numpy", "--quiet",
                                        "--wait"], {"out/w.parquet"}),
]


@pytest.mark.parametrize("category,argv,outputs", [pytest.param(c, a, o, id=f"{c}-{i}") for c, i, a, o in SUCCESSES])
def test_cli_clean_success(category, argv, outputs, ws, capfd):
    check_success(argv, ws, capfd, outputs)


@pytest.mark.parametrize("argv", [["solve", "--scene", "{in}/bad_alpha.toml"],
                                  ["render", "{in}/N1.toml", "-o", "{out}/x.png"],
                                  ["sweep", "{in}/same_points.toml", "-o", "{out}/x.parquet"],
                                  ["export", "{in}/missing_key.toml", "--format", "csv"]], ids=lambda a: a[0])
def test_scene_errors_name_file_and_problem_once(argv, ws, capfd):
    line = check_error(argv, ws, capfd)
    assert line.count(".toml") == 1 and line.count("problem 1") == 1, line


def test_flow_power_out_of_range_is_one_line(ws, capfd):
    line = check_error(["flow", "{in}/huge.toml", "--steps", "2", "--power", "-o", "{out}/f"], ws, capfd)
    assert "float64 range" in line


# ---------------------------------------------------------------------------------------------
# left behind: temporary files, killed sweeps, schedulers
# ---------------------------------------------------------------------------------------------

def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_temporary_of_a_killed_sweep_is_removed_by_the_next_run(ws, capfd):
    from explorer.io.atomic import HOST
    out = ws / "out" / "t.parquet"
    stale = ws / "out" / f".t.parquet.{HOST}.{dead_pid()}.abcd1234.parquet.tmp"
    stale.write_bytes(b"half a parquet file")
    live = ws / "out" / f".t.parquet.{HOST}.{os.getpid()}.live0000.parquet.tmp"    # a live writer's: kept
    live.write_bytes(b"in progress")
    rc, _, err, caught = run_cli(["sweep", str(ws / "in" / "s.toml"), "-o", str(out), "--backend", "numpy",
                                  "--quiet"], capfd)
    assert rc == 0, err
    assert not caught and not stderr_lines(err)
    assert out.exists() and not stale.exists() and live.exists()
    live.unlink()


def sweep_rows(path):
    import pyarrow.parquet as pq
    t = pq.read_table(path)
    return t.num_rows, sorted(map(tuple, zip(*(t.column(c).to_pylist() for c in ("problem", "n", "delta", "status")))),
                              key=repr)


def test_killed_resumable_sweep_resumes_and_leaves_nothing(ws, capfd):
    scene = str(ws / "in" / "sweep12.toml")
    out = ws / "out" / "r.parquet"
    ref = ws / "out" / "ref.parquet"
    assert main(["sweep", scene, "-o", str(ref), "--backend", "numpy", "--quiet"]) == 0
    small = ["--backend", "numpy", "--quiet", "--resume", "--chunk-segments", "60"]
    r = subprocess.run([*killed_after_parts(2), "sweep", scene, "-o", str(out), *small], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 17, r.stderr                          # killed after two durable parts
    stage = ws / "out" / ".r.parquet.parts"
    assert not out.exists() and len(list(stage.glob("family-*.parquet"))) == 2
    rc, stdout, err, caught = run_cli(["sweep", scene, "-o", str(out), "--backend", "numpy", "--resume",
                                       "--chunk-segments", "60"], capfd)
    assert rc == 0, err
    assert "2 of" in stdout and "chunks resumed" in stdout
    assert not caught
    assert not stage.exists()
    assert sweep_rows(out) == sweep_rows(ref)
    assert sorted(p.name for p in (ws / "out").iterdir()) == sorted(["afile", "dangling", "folder.png",
                                                                      "folder.parquet", "r.parquet", "ref.parquet"])


def test_resume_ignores_the_parts_of_another_sweep(ws, capfd):
    out = ws / "out" / "o.parquet"
    r = subprocess.run([*killed_after_parts(1), "sweep", str(ws / "in" / "sweep12.toml"), "-o", str(out),
                        "--backend", "numpy", "--quiet", "--resume", "--chunk-segments", "60"], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 17, r.stderr
    rc, stdout, err, caught = run_cli(["sweep", str(ws / "in" / "s.toml"), "-o", str(out), "--backend", "numpy",
                                       "--resume", "--chunk-segments", "60"], capfd)
    assert rc == 0 and not caught, err
    lines = stderr_lines(err)                                     # the killed run's lock, taken over
    assert len(lines) == 1 and "took over a lock whose holder" in lines[0], err
    assert "resumed" not in stdout
    assert sweep_rows(out)[0] == sum(1 for _ in sweep_rows(out)[1]) and not (ws / "out" / ".o.parquet.parts").exists()
    import pyarrow.parquet as pq
    assert set(pq.read_table(out).column("name").to_pylist()) == {"s"}


def test_interrupted_resumable_sweep_is_removed_by_a_plain_run(ws, capfd):
    stage = ws / "out" / ".p.parquet.parts"
    stage.mkdir()
    (stage / "manifest.json").write_text("{}")
    rc, _, err, _ = run_cli(["sweep", str(ws / "in" / "s.toml"), "-o", str(ws / "out" / "p.parquet"),
                             "--backend", "numpy"], capfd)
    assert rc == 0
    assert not stage.exists()
    assert any("removed the parts of an interrupted --resume sweep" in ln for ln in stderr_lines(err))


def test_bad_scheduler_leaves_no_folder(ws, capfd):
    pytest.importorskip("distributed")
    check_error(["sweep", "{in}/s.toml", "-o", "{out}/d", "--distributed", "--scheduler", "tcp://127.0.0.1:9",
                 "--timeout", "1"], ws, capfd, "no Dask scheduler answers")


def test_failing_distributed_chunk_is_one_line_and_leaves_nothing(ws, capfd, monkeypatch):
    pytest.importorskip("distributed")
    import explorer.io.distributed

    def fail_chunk_0(chunk, out_dir):                 # local: Dask pickles it by value to the worker
        if chunk.index == 0:
            raise RuntimeError(f"injected failure in chunk {chunk.index}")

    monkeypatch.setattr(explorer.io.distributed, "CHUNK_FAULT", fail_chunk_0)
    line = check_error(["sweep", "{in}/s.toml", "-o", "{out}/d", "--distributed", "--workers", "1", "--quiet"],
                       ws, capfd)
    assert "chunk 0" in line and "injected failure" in line


# ---------------------------------------------------------------------------------------------
# the API: DLACError for every bad value and type
# ---------------------------------------------------------------------------------------------

GOOD = dict(x0=0.0, y0=0.0, theta0=math.radians(60), x1=1.0, y1=0.0, theta1=math.radians(30))
BAD_VALUES = [None, "1", "x", math.nan, math.inf, -math.inf, [1.0], np.array([1.0, 2.0]), 1j, True, object()]


def _id(v) -> str:
    """A test id alike in every process (pytest-xdist compares them): no object's address."""
    return "object()" if type(v) is object else repr(v)


def api_cases():
    for key in GOOD:
        for v in BAD_VALUES:
            yield pytest.param(dict(GOOD, **{key: v}), -0.5, 10, "numpy", id=f"{key}={_id(v)}"[:40])
    for v in BAD_VALUES + [1.5, -3, 0, 1, 2**31, 10**30, math.nan, 39.5]:
        yield pytest.param(GOOD, -0.5, v, "numpy", id=f"N={_id(v)}"[:40])
    for v in BAD_VALUES:
        yield pytest.param(GOOD, v, 10, "numpy", id=f"alpha={_id(v)}"[:40])
    for v in [None, 5, "nope", "", "opencl:zz:9", "warp:cuda:99", ["numpy"], object()]:
        yield pytest.param(GOOD, -0.5, 10, v, id=f"backend={_id(v)}"[:40])


@pytest.mark.parametrize("kw,alpha,N,backend", list(api_cases()))
def test_api_solve_raises_dlac_error(kw, alpha, N, backend):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DLACError):
            explorer.solve(**kw, alpha=alpha, N=N, backend=backend)


@pytest.mark.parametrize("problems", [None, 5, "abc", [1, 2], [None], {"a": 1}, np.zeros(3),
                                      [G1Problem(0, 0, 1, 1, 0, 0.5, -0.5, 10), 3]], ids=repr)
def test_api_solve_problems_wrong_types(problems):
    with pytest.raises(DLACError):
        explorer.solve_problems(problems)


@pytest.mark.parametrize("call", [
    lambda: explorer.solve(**GOOD, alpha=-0.5, N=10, criterion="nope"),
    lambda: explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(-30), alpha=1e308, N=39),
    lambda: explorer.solve(**dict(GOOD, x1=0.0), alpha=-0.5, N=10),
    lambda: explorer.solve(**dict(GOOD, x0=-1e308, x1=1e308), alpha=-0.5, N=10),
    lambda: explorer.solve(0, 0, 0, 1, 0, 0, alpha=-0.5, N=10),
    lambda: explorer.solve_lac(0, 0, 1, 1, 0, 0.5, "x"),
    lambda: explorer.solve_lac(0, 0, 1, 1, 0, 0.5, -0.5, shape="Q"),
    lambda: explorer.DLACCurve([[0, 0]]),
    lambda: explorer.DLACCurve("abc"),
    lambda: explorer.DLACCurve([[0, 0], [math.nan, 1]]),
    lambda: explorer.solve(**GOOD, alpha=-0.5, N=10).chosen.curve().point("x"),
    lambda: explorer.solve(**GOOD, alpha=-0.5, N=10).chosen.curve().point(1e9),
    lambda: explorer.solve(**GOOD, alpha=-0.5, N=10).chosen.curve().sample(None),
    lambda: explorer.solve(**GOOD, alpha=-0.5, N=10).chosen.curve().sample(1),
    lambda: G1Problem(0, 0, 1, 1, 0, 0.5, -0.5, 10, name=5),
], ids=["criterion", "alpha_1e308_memory", "same_points", "chord_overflow", "straight", "lac_alpha",
        "lac_shape", "curve_one_vertex", "curve_text", "curve_nan", "point_text", "point_outside", "sample_none",
        "sample_one", "name_type"])
def test_api_bad_input_is_dlac_error(call):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DLACError):
            call()


def test_backend_error_is_the_api_error():
    assert issubclass(BackendError, DLACError) and issubclass(DLACError, ValueError)
    with pytest.raises(DLACError):
        explorer.solve(**GOOD, alpha=-0.5, N=10, backend="nonesuch")
    import kernels.errors
    assert explorer.DLACError is kernels.errors.DLACError


def test_integral_float_N_is_accepted_by_api_and_scene(tmp_path):
    a = explorer.solve(**GOOD, alpha=-0.5, N=39)
    b = explorer.solve(**GOOD, alpha=-0.5, N=39.0)
    c = explorer.solve(**GOOD, alpha=-0.5, N=np.float64(39.0))
    assert a.problem.N == b.problem.N == c.problem.N == 39 and isinstance(b.problem.N, int)
    assert [s.n for s in a.solutions] == [s.n for s in b.solutions]
    from explorer.io.scene import load_scene
    f = tmp_path / "n.toml"
    f.write_text("[defaults]\nalpha = -0.5\nN = 39.0\ntheta0 = 60\ntheta1 = 30\n[[problem]]\n")
    scene = load_scene(f)
    assert scene.problems.N.tolist() == [39] and scene.problems[0].N == 39


def test_api_memory_limit_names_the_estimate():
    from explorer.pipeline.limits import Limits
    pb = G1Problem(0, 0, math.radians(60), 1, 0, math.radians(-30), 1e5, 39)
    with pytest.raises(LimitError, match=r"about 47\.\d GiB .*bracketing grid"):
        explorer.solve_problems([pb], limits=Limits(max_memory=1 << 30))


# ---------------------------------------------------------------------------------------------
# issue 28: outputs onto inputs leave the input as it was; huge values; one writer per output
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["solve", "--scene", "{in}/s.toml", "-o", "{in}/s.toml"],
    ["export", "{in}/s.toml", "--format", "svg", "-o", "{in}/link.toml"],
    ["sweep", "{in}/s.toml", "-o", "{in}/hard.toml", "--backend", "numpy", "--resume"],
    ["render", "{in}/scene.png", "-o", "{in}/scene.png"],
], ids=lambda a: a[0])
def test_output_onto_input_leaves_the_input_as_it_was(argv, ws, capfd):
    before = {p: p.read_bytes() for p in (ws / "in").iterdir() if p.is_file()}
    check_error(argv, ws, capfd, "which this command reads; nothing was written")
    assert {p: p.read_bytes() for p in (ws / "in").iterdir() if p.is_file()} == before


@pytest.mark.parametrize("argv,needle", [
    (["solve", "--scene", "{in}/big.toml"], "'defaults.alpha' is a string of 10,000,000 characters"),
    (["render", "{in}/big_title.toml", "-o", "{out}/x.png"], "'title' is a string of 10,000,000 characters"),
], ids=["alpha_10MB", "title_10MB"])
def test_ten_megabyte_values_are_quoted_short(argv, needle, ws, capfd):
    (ws / "in" / "big.toml").write_text(SCENES["s"].replace("alpha = -0.5", f"alpha = \"{'1' * 10**7}\""))
    (ws / "in" / "big_title.toml").write_text(f"title = \"{'t' * 10**7}\"\n" + SCENES["s"])
    line = check_error(argv, ws, capfd, needle)
    assert len(line) < 300, len(line)


def test_straight_problem_gets_its_own_status_in_a_batch():
    ps = [G1Problem(0, 0, math.radians(60), 1, 0, math.radians(30), -0.5, 20), G1Problem(0, 0, 0, 1, 0, 0, -0.5, 20),
          G1Problem(0, 0, math.radians(60), 1, 0, math.radians(-30), -0.5, 20)]
    fams = explorer.solve_problems(ps)
    assert [f.choice is not None for f in fams] == [True, False, True]
    assert fams[1].solutions == [] and [r.status for r in fams[1].rejected] == ["straight_segment"]
    assert "straight segment" in fams[1].reason() and fams[1].to_dict()["reason"] == fams[1].reason()
    ref = explorer.solve_problems([ps[0], ps[2]])
    assert [s.energy for s in fams[0].solutions] == [s.energy for s in ref[0].solutions]
    with pytest.raises(InputError):
        explorer.solve(0, 0, 0, 1, 0, 0, alpha=-0.5, N=20)


def test_view_of_an_unsolvable_problem_is_one_line(ws, capfd):
    pytest.importorskip("glfw")
    if not os.environ.get("DISPLAY"):
        pytest.skip("no display (CI runs under xvfb-run)")
    r = subprocess.run([sys.executable, "-m", "explorer", "view", str(ws / "in" / "N_1e7_c.toml"), "--backend", "numpy",
                        "--screenshot", str(ws / "out" / "v.png")], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)                          # a window of its own: in a process of its own
    lines = stderr_lines(r.stderr)
    assert r.returncode == 2 and len(lines) == 1 and "problem 1: this request needs about" in lines[0], r.stderr
    assert not (ws / "out" / "v.png").exists() and not (ws / "out" / ".v.png.lock").exists()


HOLDER = ("import sys, time\nfrom explorer.io.lock import output_locks\n"
          "with output_locks([sys.argv[1]]):\n    print('held', flush=True)\n    time.sleep(float(sys.argv[2]))\n")


def hold(path, seconds=120.0):
    """A process holding the lock of `path` (as a running dlac would), once it says so."""
    p = subprocess.Popen([sys.executable, "-c", HOLDER, str(path), str(seconds)], cwd=ROOT, stdout=subprocess.PIPE,
                         text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.stdout.readline().strip() == "held"
    return p


def test_second_writer_is_refused_naming_the_holder_then_takes_over_after_kill_9(ws, capfd):
    out = ws / "out" / "r.parquet"
    stage = ws / "out" / ".r.parquet.parts"                 # a live --resume run's parts
    stage.mkdir()
    (stage / "manifest.json").write_text("{}")
    p = hold(out)
    try:
        for extra in ([], ["--resume"], ["--candidates"]):
            line = check_error(["sweep", "{in}/s.toml", "-o", str(out), "--backend", "numpy"] + extra, ws, capfd,
                               f"another dlac run (pid {p.pid} on this host) is writing it")
            assert "--wait" in line
        assert (stage / "manifest.json").exists()           # a plain run never deletes a live run's parts
        os.kill(p.pid, 9)
        p.wait()
    finally:
        p.kill()
        p.wait()
        p.stdout.close()
    assert (ws / "out" / ".r.parquet.lock").exists()         # the killed holder's, stamped with its pid
    rc, _, err, caught = run_cli(["sweep", str(ws / "in" / "s.toml"), "-o", str(out), "--backend", "numpy",
                                  "--quiet"], capfd)
    assert rc == 0 and not caught, err
    assert f"took over a lock whose holder (pid {p.pid}) ended without releasing it" in err
    assert out.exists() and not stage.exists() and not (ws / "out" / ".r.parquet.lock").exists()


def test_wait_waits_for_the_holder(ws, capfd):
    import time
    out = ws / "out" / "w.json"
    p = hold(out, 1.5)
    t = time.monotonic()
    try:
        rc, _, err, caught = run_cli(fill(S + ["--alpha", "-1", "--N", "20", "-o", str(out), "--wait"], ws), capfd)
    finally:
        p.wait()
        p.stdout.close()
    assert rc == 0 and not caught and not stderr_lines(err), err
    assert time.monotonic() - t > 0.8                        # it waited for the holder's release
    assert out.exists() and not (ws / "out" / ".w.json.lock").exists()


def test_lock_is_released_when_its_process_dies():
    """filelock's flock: the kernel releases it when the holder ends, however it ends."""
    import tempfile
    from explorer.io.lock import holder, output_locks
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "x.parquet"
        p = hold(out)
        assert holder(out) == f"pid {p.pid} on this host"
        with pytest.raises(OutputError, match=f"pid {p.pid}"):
            with output_locks([out]):
                pass
        p.kill()
        p.wait()
        p.stdout.close()
        with output_locks([out]) as held:
            assert held.stale == [p.pid] and holder(out) == f"pid {os.getpid()} on this host"
        assert not (Path(d) / ".x.parquet.lock").exists()


@pytest.fixture
def small_fs(tmp_path):
    """mount(ro=False, size): a tmpfs of its own in the test's folder (root only: skipped else)."""
    mounted = []

    def mount(ro=False, size="1m"):
        target = tmp_path / f"fs{len(mounted)}"
        target.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}" + (",ro" if ro else ""), "tmpfs", str(target)],
                           capture_output=True)
        if r.returncode:
            pytest.skip("cannot mount a tmpfs here (needs root)")
        mounted.append(target)
        return target
    yield mount
    for t in mounted:
        subprocess.run(["umount", "-l", str(t)], capture_output=True)


def fill_up(folder: Path, leave: int) -> Path:
    """Fill the file system of `folder`, then free `leave` bytes."""
    filler = folder / "filler"
    with open(filler, "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass
    os.truncate(filler, max(0, filler.stat().st_size - leave))
    return filler


def test_full_disk_is_one_line_plain_leaves_nothing_resume_keeps_its_parts(ws, capfd, small_fs):
    fs = small_fs()
    plain = ["sweep", "{in}/sweep12.toml", "-o", str(fs / "p.parquet"), "--backend", "numpy", "--quiet"]
    resume = ["sweep", "{in}/sweep12.toml", "-o", str(fs / "r.parquet"), "--backend", "numpy", "--quiet", "--resume",
              "--chunk-segments", "60"]
    r = subprocess.run(killed_after_parts(2) + fill(resume, ws), cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 17, r.stderr                         # two durable parts, then killed
    stage = fs / ".r.parquet.parts"
    assert len(list(stage.glob("family-*.parquet"))) == 2
    fill_up(fs, 4096)                                            # less than a part and its manifest
    rc, stdout, err, caught = run_cli(fill(resume, ws), capfd)
    lines = [ln for ln in stderr_lines(err) if "took over a lock" not in ln]
    assert rc == 2 and len(lines) == 1 and "No space left on device" in lines[0] and not caught, err
    assert len(list(stage.glob("family-*.parquet"))) == 2 and not (fs / "r.parquet").exists()   # kept
    before = snapshot(fs)
    check_error(plain, ws, capfd, "No space left on device")     # plain: nothing of it left
    assert snapshot(fs) == before
    (fs / "filler").unlink()
    rc, stdout, err, _ = run_cli(fill([a for a in resume if a != "--quiet"], ws), capfd)
    assert rc == 0 and "2 of" in stdout and "chunks resumed" in stdout, err
    ref = ws / "out" / "ref.parquet"
    assert main(["sweep", str(ws / "in" / "sweep12.toml"), "-o", str(ref), "--backend", "numpy", "--quiet"]) == 0
    assert sweep_rows(fs / "r.parquet") == sweep_rows(ref)
    assert sorted(p.name for p in fs.iterdir()) == ["r.parquet"]


@pytest.mark.parametrize("argv", [
    S + ["--alpha", "-1", "--N", "20", "-o", "{fs}/x.json"],
    ["sweep", "{in}/s.toml", "-o", "{fs}/x.parquet", "--backend", "numpy"],
    ["render", "{in}/s.toml", "-o", "{fs}/x.png"],
    ["flow", "{in}/c.toml", "--steps", "2", "-o", "{fs}/f"],
], ids=lambda a: a[0])
def test_read_only_folder_is_one_line(argv, ws, capfd, small_fs):
    fs = small_fs(ro=True)
    check_error([a.replace("{fs}", str(fs)) for a in argv], ws, capfd, "Read-only file system")
