"""The one error type of the kernel layer."""


class BackendError(ValueError):
    """Unknown backend name or missing device."""
