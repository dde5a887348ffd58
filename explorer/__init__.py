"""dlac-explorer: G1 Hermite interpolation with discrete log-aesthetic curves (dLAC).

    fam = explorer.solve(x0, y0, theta0, x1, y1, theta1, alpha=-2/3, N=39)   # a Family
    fam.chosen                      # the minimum-energy member, an explorer.Solution
    fam.chosen.curve()              # ... as a curve object (explorer.DLACCurve)
    explorer.solve_lac(x0, y0, theta0, x1, y1, theta1, alpha)   # smooth LACs (explorer.SmoothLAC)
    explorer.spline(points, alpha=-1, N=39)    # a dLAC spline through a row of points
"""
from .model.curve import Curve, DLACCurve, Samples
from .model.errors import DLACError
from .model.family import Family, Rejected, Solution
from .model.problem import G1Problem
from .pipeline.solve import solve, solve_problems
from .theory.lacg1 import SmoothLAC, solve_lac
from . import spline            # explorer.spline(points, ...): dLAC splines (a callable module)

__version__ = "0.1.0"
__all__ = ["Curve", "DLACCurve", "DLACError", "Family", "G1Problem", "Rejected", "Samples", "SmoothLAC",
           "Solution", "solve", "solve_lac", "solve_problems", "spline", "__version__"]
