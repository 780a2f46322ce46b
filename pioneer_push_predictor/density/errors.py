"""Errors of the density core."""


class DensityError(ValueError):
    """A kernel density got inconsistent arrays, a bad bandwidth or an empty support."""
