"""Colours (RGBA floats in 0..1) and colour maps of the viewer."""
from __future__ import annotations

import numpy as np


def hex_rgba(h: str, a: float = 1.0) -> tuple[float, float, float, float]:
    h = h.lstrip("#")
    return (int(h[0:2], 16) / 255, int(h[2:4], 16) / 255, int(h[4:6], 16) / 255, a)


PAGE = hex_rgba("#f3f4f6")
PANEL = hex_rgba("#ffffff")
BORDER = hex_rgba("#d7dbe0")
INK = hex_rgba("#1d2330")
INK_SOFT = hex_rgba("#5b6472")
INK_FAINT = hex_rgba("#8d95a1")
GRID = hex_rgba("#eceef1")
CHORD = hex_rgba("#9aa1ab")
TANGENT = hex_rgba("#2f3542")
VERTEX = hex_rgba("#1d2330")
HANDLE = hex_rgba("#ffb000")      # the live viewer's handle under the mouse or being dragged
COMB = hex_rgba("#9c7bbd")
COMB_TIPS = hex_rgba("#6a4c93")
# the chosen curve, as in the paper's Fig. 11
INFLECTION = hex_rgba("#d62728")   # inflection edge
NEGATIVE = hex_rgba("#2ca02c")     # segments of negative turning
POSITIVE = hex_rgba("#1f77b4")     # segments of positive turning
SHAPE_C = hex_rgba("#e8a35c")
SHAPE_S = hex_rgba("#6c9fd1")
NONE = hex_rgba("#e3e5e8")
HATCH = hex_rgba("#b5bac2")
STATUS_SHADE = {                   # infeasible regions of the parameter maps
    "violates_83": hex_rgba("#c9ccd2"),
    "violates_84": hex_rgba("#dadce0"),
    "kappa_nonpositive": hex_rgba("#eceef0"),
    "n_equals_N_over_2": hex_rgba("#a9aeb6"),
    "z_nonpositive": hex_rgba("#7d838d"),
    "q0_nonpositive": hex_rgba("#7d838d"),
}
WHY_NONE = {                       # design maps: why a problem has no feasible member
    "no_candidate": hex_rgba("#d4d4d4"),
    "no_root": hex_rgba("#9c9c9c"),
    "z_nonpositive": hex_rgba("#9cc9a9"),
    "q0_nonpositive": hex_rgba("#4f8a6b"),
    "non_finite": hex_rgba("#3d3d3d"),
    "straight_segment": hex_rgba("#f2d7d5"),
    "violates_83": hex_rgba("#c9ccd2"),
    "violates_84": hex_rgba("#b7c4d6"),
}

# plasma, sampled (matplotlib's data, public domain) and trimmed to its readable middle
_PLASMA = np.array([
    [0.050, 0.030, 0.528], [0.254, 0.014, 0.615], [0.417, 0.001, 0.658], [0.562, 0.051, 0.642],
    [0.692, 0.165, 0.564], [0.798, 0.280, 0.470], [0.881, 0.393, 0.383], [0.949, 0.517, 0.295],
    [0.988, 0.652, 0.211], [0.988, 0.808, 0.145], [0.940, 0.975, 0.131],
])


def _ramp(stops: np.ndarray, t) -> np.ndarray:
    """stops[i] (1 - f) + stops[i + 1] f at t (len(stops) - 1) = i + f, one channel at a time
    (the same products and sums as broadcasting the (..., 1) weights over the channels, which
    is several times slower: a 256 x 256 design map's energy colours 5 -> 1 ms)."""
    t = np.clip(np.asarray(t, float), 0.0, 1.0) * (len(stops) - 1)
    i = np.minimum(t.astype(int), len(stops) - 2)
    f = t - i
    g = 1 - f
    j = i + 1
    out = np.empty(t.shape + stops.shape[1:])
    for c in range(stops.shape[1]):
        col = stops[:, c]
        out[..., c] = col[i] * g + col[j] * f
    return out


def energy_color(t) -> np.ndarray:
    """Family members by energy: t = 0 lowest (deep violet) .. 1 highest (amber)."""
    return _ramp(_PLASMA[1:9], t)


def rgba(rgb, a: float = 1.0) -> tuple[float, float, float, float]:
    r, g, b = (float(v) for v in np.asarray(rgb)[:3])
    return (r, g, b, a)


# parameter maps: the sign of the residual picks the hue, the energy the lightness (dark = low)
_POS = np.array([[0.55, 0.23, 0.03], [0.88, 0.51, 0.08], [0.99, 0.72, 0.39], [1.00, 0.91, 0.80]])
_NEG = np.array([[0.18, 0.10, 0.42], [0.42, 0.35, 0.67], [0.70, 0.67, 0.84], [0.91, 0.90, 0.96]])


def residual_energy_rgb(sign_pos, t) -> np.ndarray:
    """RGB of a map cell: hue by the sign of the residual, lightness by normalised energy t."""
    pos, neg = _ramp(_POS, t), _ramp(_NEG, t)
    return np.where(np.asarray(sign_pos)[..., None], pos, neg)


def to_u8(rgb) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgb) * 255), 0, 255).astype(np.uint8)
