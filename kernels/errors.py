"""The one error type of the package, defined at the bottom layer so that every layer raises it.

DLACError: bad input (G1 data, a parameter, a scene, a path), a request that cannot fit, or no
curve for the data; explorer.DLACError is this class.  A ValueError, so that callers that
catch ValueError keep working.  BackendError: an unknown backend name or a missing device.
"""


class DLACError(ValueError):
    """Bad G1 data, an unsupported parameter, an invalid scene, or no curve for the data."""


class BackendError(DLACError):
    """Unknown backend name or missing device."""
