"""dlac-explorer: G1 Hermite interpolation with discrete log-aesthetic curves (dLAC).

    fam = explorer.solve(x0, y0, theta0, x1, y1, theta1, alpha=-2/3, N=39)   # a Family
    fam.chosen                      # the minimum-energy member, an explorer.Solution
    fam.chosen.curve()              # ... as a curve object (explorer.DLACCurve)
    explorer.solve_lac(x0, y0, theta0, x1, y1, theta1, alpha)   # smooth LACs (explorer.SmoothLAC)
    explorer.spline(points, alpha=-1, N=39)    # a dLAC spline through a row of points
    explorer.sweep(...)             # a parameter sweep as a table (explorer.notebook)
    except explorer.DLACError       # every error of the package; its kinds: InputError, LimitError,
                                    # OutputError, BackendError, MissingDependency (kernels.errors)

`import explorer` loads nothing beyond the standard library: each public name is resolved on its
first use by a module __getattr__ (PEP 562, no extra dependency), so that the `dlac` command line
and a program that needs one name pay only for what they use (explorer.solve brings numpy and the
pipeline, explorer.solve_lac scipy).  dir(explorer) and __all__ list every public name;
`from explorer import solve` works as with eager imports.  __version__ is pyproject.toml's
`version`, the one place it is written (see _version).
"""
import importlib

# public name -> (module, attribute); attribute None: the module itself
_LAZY = {
    "Curve": ("explorer.model.curve", "Curve"),
    "DLACCurve": ("explorer.model.curve", "DLACCurve"),
    "Samples": ("explorer.model.curve", "Samples"),
    "DLACError": ("explorer.model.errors", "DLACError"),
    "InputError": ("explorer.model.errors", "InputError"),
    "LimitError": ("explorer.model.errors", "LimitError"),
    "OutputError": ("explorer.model.errors", "OutputError"),
    "BackendError": ("explorer.model.errors", "BackendError"),
    "MissingDependency": ("explorer.model.errors", "MissingDependency"),
    "Family": ("explorer.model.family", "Family"),
    "Rejected": ("explorer.model.family", "Rejected"),
    "Solution": ("explorer.model.family", "Solution"),
    "G1Problem": ("explorer.model.problem", "G1Problem"),
    "solve": ("explorer.pipeline.solve", "solve"),
    "solve_problems": ("explorer.pipeline.solve", "solve_problems"),
    "SmoothLAC": ("explorer.theory.lacg1", "SmoothLAC"),
    "solve_lac": ("explorer.theory.lacg1", "solve_lac"),
    "spline": ("explorer.splines", "spline"),   # the function; explorer.splines the package
    "sweep": ("explorer.notebook", "sweep"),
}

__all__ = sorted([*_LAZY, "__version__"])


def _version() -> str:
    """pyproject.toml's version where this package runs from a checkout (the file beside the
    package names dlac-explorer: an editable install's metadata would keep the version of the day
    it was installed), else the installed distribution's metadata."""
    from pathlib import Path
    pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
    try:
        import tomllib
        with open(pyproject, "rb") as f:
            project = tomllib.load(f).get("project", {})
        if project.get("name") == "dlac-explorer" and project.get("version"):
            return str(project["version"])
    except (OSError, ValueError, ImportError):
        pass
    from importlib import metadata
    try:
        return metadata.version("dlac-explorer")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def __getattr__(name):
    if name == "__version__":
        value = _version()
    elif name in _LAZY:
        module, attr = _LAZY[name]
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:        # a missing dependency of the module: say which
                raise
            raise AttributeError(f"module 'explorer' has no attribute {name!r} ({module} is missing)") from e
        value = mod if attr is None else getattr(mod, attr)
    else:
        raise AttributeError(f"module 'explorer' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
