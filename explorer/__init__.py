"""dlac-explorer: G1 Hermite interpolation with discrete log-aesthetic curves (dLAC)."""
from .model.errors import DLACError
from .model.family import Family, Rejected, Solution
from .model.problem import G1Problem
from .pipeline.solve import solve, solve_problems
from . import spline            # explorer.spline(points, ...): dLAC splines (a callable module)

__version__ = "0.1.0"
__all__ = ["DLACError", "Family", "G1Problem", "Rejected", "Solution", "solve", "solve_problems", "spline",
           "__version__"]
