"""dlac-explorer: G1 Hermite interpolation with discrete log-aesthetic curves (dLAC)."""
from .errors import DLACError
from .family import Family, Rejected, Solution
from .problem import G1Problem
from .solve import solve, solve_problems

__version__ = "0.1.0"
__all__ = ["DLACError", "Family", "G1Problem", "Rejected", "Solution", "solve", "solve_problems", "__version__"]
