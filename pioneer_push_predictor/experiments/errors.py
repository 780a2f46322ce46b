"""Errors of the simulated-experiment layer."""


class ExperimentError(ValueError):
    """An experiment cannot be run with these inputs (the message says why)."""


class CollectError(ExperimentError):
    """A data-collection request cannot be met (bad settings, no feasible placement)."""


class DatasetError(ExperimentError):
    """A dataset file or record is missing, malformed or of another format version."""
