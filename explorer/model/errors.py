"""The one error type the API raises for bad input (the CLI turns it into a one-line message)."""


class DLACError(ValueError):
    """Bad G1 data, an unsupported parameter, an invalid scene, or no curve for the data."""
