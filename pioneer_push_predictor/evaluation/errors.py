"""Errors of the evaluation package."""


class EvaluationError(ValueError):
    """An evaluation cannot run with these settings (the message says why)."""
