"""Errors of the training package."""


class TrainingError(ValueError):
    """A training set or model cannot be made from these inputs (the message says why)."""
