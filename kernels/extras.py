"""The optional libraries and the extra of dlac-explorer that brings each (pyproject.toml's
[project.optional-dependencies]): a missing one is one MissingDependency line (a DLACError) that names the extra and
its pip command, which the CLI prints as `dlac: error: ...` with exit status 2."""
from __future__ import annotations

import importlib

from .errors import DLACError, MissingDependency

# importable name -> extra
EXTRA = {"pyopencl": "opencl", "warp": "warp", "moderngl": "render", "glfw": "view", "ezdxf": "cad",
         "dask": "dask", "distributed": "dask"}


def missing(module: str, what: str, error: type[DLACError] = MissingDependency) -> DLACError:
    """The error for `what` (a feature) when `module` is not installed."""
    extra = EXTRA[module]
    return error(f"{what} needs {module}, the '{extra}' extra: pip install \"dlac-explorer[{extra}]\"")


def require(module: str, what: str, error: type[DLACError] = MissingDependency):
    """`module`, imported; `missing(...)` where it is not installed, one line where it is installed
    but does not import (a broken native library)."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        if getattr(e, "name", None) in (module, module.split(".")[0]):
            raise missing(module, what, error) from None
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise error(f"{what}: {module} is installed but does not import ({first})") from None
