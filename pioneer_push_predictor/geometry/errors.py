"""Errors of the geometry core."""


class GeometryError(ValueError):
    """An array has the wrong shape or holds a degenerate rotation."""
