"""Errors of the learning core."""


class LearningError(ValueError):
    """A model cannot be learned or applied to this input (the message says why)."""


class ModelFileError(LearningError):
    """A model file is missing, damaged, or of another format version."""
