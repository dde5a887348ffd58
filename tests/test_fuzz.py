"""Hypothesis fuzz over G1 data, alpha and N: DLACError or finite solutions, nothing else."""
import math

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

import explorer
from explorer import DLACError

coord = st.floats(-1e3, 1e3, allow_nan=False)
angle = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)
alpha = st.one_of(st.floats(-6.0, 4.0, allow_nan=False), st.sampled_from([1.0, -1.0, 0.0, 2.0, -2 / 3]))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(coord, coord, angle, coord, coord, angle, alpha, st.integers(2, 60))
def test_fuzz_solve(x0, y0, t0, x1, y1, t1, a, N):
    try:
        fam = explorer.solve(x0, y0, t0, x1, y1, t1, alpha=a, N=N)
    except DLACError as e:
        assert str(e)
        return
    assert fam.shape in ("C", "S")
    if fam.choice is None:
        assert fam.reason()
    for s in fam.solutions:
        for v in (s.energy, s.energy_direct, s.kappa, s.endpoint_error):
            assert math.isfinite(v)
        for arr in (s.q, s.u, s.curvature, s.turning, s.vertices, s.riccati_residual):
            assert np.all(np.isfinite(arr))
        assert np.all(s.q > 0)
        assert s.vertices.shape == (N + 2, 2)
