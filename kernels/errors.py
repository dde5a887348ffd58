"""The error types of the package, defined at the bottom layer so that every layer raises them.

DLACError is the base of all of them (explorer.DLACError is this class; the CLI prints any of
them as one line, exit status 2).  A ValueError, so that callers that catch ValueError keep
working.  Raised as DLACError itself: valid input for which no curve exists or a solve fails
numerically (no feasible member, a quadrature or a flow step that does not converge).

    InputError         bad input: a scene value, a flag, a number, a path to read that is missing
    LimitError         a request beyond a limit: memory, work, problem count, sizes and lengths
    OutputError        an output that cannot be written: its folder, the input as output, a lock
                       held by another run; an OSError too
    BackendError       an unknown backend name, a missing device or GL driver
    MissingDependency  an optional package that is not installed (kernels.extras names its extra);
                       an ImportError too
"""


class DLACError(ValueError):
    """Bad G1 data, an unsupported parameter, an invalid scene, or no curve for the data."""


class InputError(DLACError):
    """Bad input: a scene value, a flag, a number, or a path to read that does not exist."""


class LimitError(DLACError):
    """A request beyond a limit: memory (--max-memory), work (--max-work), problem count
    (--max-problems), sizes (N, pixels, text lengths, nesting)."""


class OutputError(DLACError, OSError):
    """An output that cannot be written (its folder, its name, the input as output, a lock held)."""


class BackendError(DLACError):
    """Unknown backend name or missing device."""


class MissingDependency(DLACError, ImportError):
    """An optional package that is not installed (kernels.extras: the message names the extra)."""


__all__ = ["BackendError", "DLACError", "InputError", "LimitError", "MissingDependency", "OutputError"]
