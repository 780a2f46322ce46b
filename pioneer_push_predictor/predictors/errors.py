"""Errors of the predictor registry."""


class PredictorError(RuntimeError):
    """A predictor cannot be built or cannot answer; the message says why."""
