"""The one error type the API raises for bad input (the CLI turns it into a one-line message):
kernels.errors.DLACError itself, of which kernels.BackendError is a subclass."""
from kernels.errors import BackendError, DLACError

__all__ = ["BackendError", "DLACError"]
