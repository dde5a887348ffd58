"""The status codes are defined once (kernels/status.py) and reach every backend from there."""
from __future__ import annotations

from kernels import reference as ref
from kernels.status import STATUS, STATUS_NAMES, opencl_defines


def test_status_codes_are_the_names_positions():
    assert [STATUS[name] for name in STATUS_NAMES] == list(range(len(STATUS_NAMES)))
    assert ref.STATUS is STATUS and ref.STATUS_NAMES is STATUS_NAMES


def test_opencl_gets_every_code_as_a_definition():
    defines = dict(d[2:].split("=") for d in opencl_defines())
    assert defines == {f"ST_{name.upper()}": str(code) for name, code in STATUS.items()}


def test_warp_constants_are_the_codes():
    import pytest
    pytest.importorskip("warp")
    from kernels.warp import common
    for name in ("ok", "z_nonpositive", "non_finite", "q0_nonpositive"):
        assert getattr(common, f"ST_{name.upper()}") == STATUS[name]
