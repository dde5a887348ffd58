"""Status codes of a candidate or root, defined once for every backend.

Kernels return the integer, explorer the name.  The numpy reference reads STATUS; the OpenCL
programs get the codes as preprocessor definitions (opencl_defines, ST_<NAME>); Warp as
constants (kernels.warp.common).
"""
from __future__ import annotations

STATUS_NAMES = (
    "ok",                 # 0
    "no_root",            # 1  (80) has no root delta in (0, inf)
    "z_nonpositive",      # 2  (79) gives z <= 0
    "violates_83",        # 3  theta_I < -pi/2
    "violates_84",        # 4  theta_I > 0
    "kappa_nonpositive",  # 5  (82) gives kappa <= 0
    "n_equals_N_over_2",  # 6  (82) undefined
    "non_finite",         # 7  overflow in float64 for this alpha and N
    "q0_nonpositive",     # 8  C-shaped: (71) gives q_0 <= 0
    # problem level (a sweep's row for a problem without a feasible member; no kernel sets these)
    "no_candidate",       # 9  S-shaped: no inflection edge n inside Lemma 7.1 (85)
    "straight_segment",   # 10 both tangents along the chord: no dLAC of nonzero turning angle
    # host level (explorer.pipeline.twosided; no kernel sets it)
    "inflecting",         # 11 C member of C-shaped data whose smooth LAC inflects (docs/two_sided_s.md (116))
)
STATUS = {name: i for i, name in enumerate(STATUS_NAMES)}


def opencl_defines() -> list[str]:
    """Build options -DST_OK=0 ... for the OpenCL programs."""
    return [f"-DST_{name.upper()}={code}" for name, code in STATUS.items()]
