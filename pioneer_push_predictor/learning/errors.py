"""Errors of the learning core."""


class LearningError(ValueError):
    """A model cannot be learned or applied to this input (the message says why)."""


class NoContactError(LearningError):
    """The object as seen offers no contact of the kind a prediction needs (no reachable
    link pose, or no features near the ground for object–environment experts)."""


class ModelFileError(LearningError):
    """A model file is missing, damaged, or of another format version."""
