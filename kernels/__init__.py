"""Kernel operations for the dLAC explorer, one name per operation across backends.

Backends: "numpy" (the reference, kernels.reference).  get_backend(name) returns an object
with the operations as attributes; available_backends() lists those usable here.
"""
from __future__ import annotations

from . import reference


class BackendError(ValueError):
    """Unknown backend name or missing device."""


def available_backends() -> list[str]:
    return ["numpy"]


def get_backend(name: str):
    if name == "numpy":
        return reference
    raise BackendError(f"unknown backend {name!r}; available: {', '.join(available_backends())}")
