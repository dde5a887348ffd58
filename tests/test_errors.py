"""The error types under DLACError, and the one atomic writer and output check they come from.

Each kind is raised where its cause is (kernels.errors): a caller tells them apart by type, the
CLI prints every one as one line with exit status 2."""
from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest

import explorer
from explorer import BackendError, DLACError, InputError, LimitError, MissingDependency, OutputError
from explorer.cli import main
from explorer.model.atomic import HOST, atomic_path, check_target, write_bytes_atomic
from kernels import get_backend
from kernels.extras import missing

KINDS = (InputError, LimitError, OutputError, BackendError, MissingDependency)


def test_every_kind_is_a_dlac_error_and_what_else_it_is():
    for kind in KINDS:
        assert issubclass(kind, DLACError) and issubclass(kind, ValueError)
        assert getattr(explorer, kind.__name__) is kind
    assert issubclass(OutputError, OSError) and not issubclass(InputError, OSError)
    assert issubclass(MissingDependency, ImportError) and not issubclass(LimitError, ImportError)
    assert len(set(KINDS)) == len(KINDS) and not any(issubclass(a, b) for a in KINDS for b in KINDS if a is not b)


def test_each_cause_raises_its_kind(tmp_path):
    good = (0, 0, math.radians(60), 1, 0, math.radians(30))
    with pytest.raises(InputError):
        explorer.solve(*good, alpha=-0.5, N=1)
    with pytest.raises(InputError):
        explorer.solve(0, 0, 0.0, 2, 0, 0.0, alpha=-0.5, N=10)           # the straight segment
    with pytest.raises(LimitError):
        explorer.solve(*good, alpha=-0.5, N=2 ** 40)
    with pytest.raises(BackendError):
        get_backend("warp:cuda:17")
    assert type(missing("ezdxf", "DXF export")) is MissingDependency
    c = explorer.DLACCurve([[0, 0], [1, 0], [1, 1]])
    with pytest.raises(OutputError):
        c.to_svg(tmp_path / "no" / "c.svg")
    with pytest.raises(OutputError):
        c.to_svg(tmp_path)
    with pytest.raises(InputError):
        c.point(3.0)


def test_no_curve_is_a_plain_dlac_error():
    """Valid data without a curve: DLACError itself, none of the kinds of bad input or limits."""
    from explorer.model.problem import G1Problem
    from explorer.theory.lacg1 import solve_s
    with pytest.raises(DLACError) as e:
        solve_s(G1Problem(0, 0, 1.0, 1, 0, 0.5, alpha=0.5, N=39))
    assert type(e.value) is DLACError


@pytest.mark.parametrize("argv, cause", [
    (["solve", "--start", "0,0", "--end", "1,0", "--theta0", "60", "--theta1", "30", "--alpha", "x", "--N", "9"],
     "a bad number"),
    (["solve", "--start", "0,0", "--end", "1,0", "--theta0", "60", "--theta1", "30", "--alpha", "-0.5", "--N", "9",
      "-o", "{tmp}/no/such/folder/x.json"], "an output folder that does not exist"),
    (["solve", "--start", "0,0", "--end", "1,0", "--theta0", "60", "--theta1", "30", "--alpha", "-0.5", "--N", "9",
      "--backend", "nope"], "an unknown backend"),
])
def test_the_cli_prints_every_kind_as_one_line_exit_2(argv, cause, tmp_path, capsys):
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dlac: error: ") and err.count("\n") == 1, (cause, err)


def test_check_target(tmp_path):
    assert check_target(tmp_path / "a.json") == tmp_path / "a.json"
    with pytest.raises(OutputError, match="it is a folder"):
        check_target(tmp_path)
    assert check_target(tmp_path, folder_ok=True) == tmp_path          # an output that is a folder
    with pytest.raises(OutputError, match="does not exist"):
        check_target(tmp_path / "no" / "a.json")
    with pytest.raises(OutputError, match="does not exist"):
        check_target(tmp_path / "no" / "d", folder_ok=True)
    with pytest.raises(OutputError):
        check_target(tmp_path / ("x" * 300))                              # ENAMETOOLONG: one line


def test_check_target_writable(tmp_path, monkeypatch):
    """writable=True asks os.access of the folder written in: the target's folder, or the target
    itself where it is a folder output (os.access answers no here: root may write anywhere)."""
    asked = []
    monkeypatch.setattr(os, "access", lambda path, mode: asked.append((str(path), mode)) or False)
    check_target(tmp_path / "a.parquet")                                  # not asked: passes
    assert asked == []
    with pytest.raises(OutputError, match="is not writable"):
        check_target(tmp_path / "a.parquet", writable=True)
    with pytest.raises(OutputError, match="is not writable"):
        check_target(tmp_path, folder_ok=True, writable=True)
    assert asked == [(str(tmp_path), os.W_OK)] * 2
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputError):
        check_target(tmp_path / "d", folder_ok=True, writable=True)
    assert asked[-1] == (str(tmp_path / "d"), os.W_OK)


def test_the_writers_own_error_passes_through_unwrapped(tmp_path):
    """An OutputError raised while writing (an OSError too) is not wrapped in a second one."""
    with pytest.raises(OutputError) as e:
        with atomic_path(tmp_path / "a.bin"):
            raise OutputError("cannot write b.bin: it is a folder")
    assert str(e.value) == "cannot write b.bin: it is a folder"
    assert list(tmp_path.iterdir()) == []                                # the temporary is gone


def test_curve_export_uses_the_one_writer(tmp_path):
    """DLACCurve.to_svg writes through explorer.model.atomic: a dead process's temporary of the
    same target is removed, a live one's kept, the file written whole, durable or not."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    stale = tmp_path / f".c.svg.{HOST}.{p.pid}.abcd1234.tmp"
    live = tmp_path / f".c.svg.{HOST}.{os.getpid()}.live0000.tmp"
    stale.write_bytes(b"half")
    live.write_bytes(b"in progress")
    text = explorer.DLACCurve([[0, 0], [1, 0], [1, 1]]).to_svg(tmp_path / "c.svg")
    assert (tmp_path / "c.svg").read_text() == text
    assert not stale.exists() and live.exists()
    write_bytes_atomic(tmp_path / "d.bin", b"x" * 10, durable=True)
    assert (tmp_path / "d.bin").read_bytes() == b"x" * 10
