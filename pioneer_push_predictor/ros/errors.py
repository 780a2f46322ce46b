"""Errors of the ROS layer's clients (:mod:`pioneer_push_predictor.ros.client`) and of the
programs built on them (the demo). Each message says what did not work and, where it
helps, what to do."""

from __future__ import annotations


class RosError(RuntimeError):
    """Base class: something over ROS did not work."""


class NoAnswerError(RosError):
    """Nothing answered in time: no server, no reply, no message on a topic."""


class RefusedError(RosError):
    """A server answered, with a refusal; ``status`` is the answer's status code (the
    service's or action's constants; None where it has none), ``message`` its reason."""

    def __init__(self, text: str, status: int | None = None, message: str = "") -> None:
        super().__init__(text)
        self.status = status
        self.message = message


class DemoError(RosError):
    """``pioneer-push demo`` cannot go on; the message says why and what to do."""
