"""The default tolerances of the regression checks (no imports: the pytest plugin reads them
at start-up)."""
THRESHOLD = 48          # a pixel differs when one of its channels differs by more than this (0..255)
TOLERANCE = 0.005       # share of differing pixels a render may have and still pass
RTOL = 1e-6             # relative change of a golden number that counts as a regression
