"""Errors of the simulator core."""


class SimError(ValueError):
    """Base class: bad input to the simulated world (object files, poses, settings)."""


class ObjectFileError(SimError):
    """An object file is missing, malformed, or describes an impossible shape."""


class SimulationError(RuntimeError):
    """MuJoCo reported a numerical problem (warnings, NaN state) during a rollout."""
