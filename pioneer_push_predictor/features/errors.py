"""Errors of the surface-feature core."""


class FeaturesError(ValueError):
    """A cloud cannot give features: empty, all invalid, no ground, no object, bad shape."""
