"""Errors of the shape reconstruction."""


class ReconstructionError(ValueError):
    """The shot does not show enough of the object to build a collision shape."""
