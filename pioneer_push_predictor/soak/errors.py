"""Errors of the soak and load helpers."""


class SoakError(RuntimeError):
    """A soak or load helper cannot do what was asked; the message says why."""
