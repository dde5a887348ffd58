"""The error types the API raises (the CLI turns each into a one-line message, exit 2): those of
kernels.errors, DLACError the base of InputError, LimitError, OutputError, BackendError and
MissingDependency."""
from kernels.errors import BackendError, DLACError, InputError, LimitError, MissingDependency, OutputError

__all__ = ["BackendError", "DLACError", "InputError", "LimitError", "MissingDependency", "OutputError"]
