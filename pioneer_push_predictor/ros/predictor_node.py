"""``predictor_node``: serves ``/predict_push`` (SPEC §4).

Until a model is loaded the service answers ``success: false`` with the reason.
"""

from __future__ import annotations

import rclpy
from pioneer_push_predictor_interfaces.srv import PredictPush
from rclpy.node import Node

NO_MODEL_MESSAGE = "no model loaded"


class PredictorNode(Node):
    """Predicts object motions under pushes from the latest surface features."""

    def __init__(self, **kwargs) -> None:
        super().__init__("predictor_node", **kwargs)
        self._service = self.create_service(PredictPush, "predict_push", self._on_predict)

    def _on_predict(
        self, request: PredictPush.Request, response: PredictPush.Response
    ) -> PredictPush.Response:
        response.success = False
        response.message = NO_MODEL_MESSAGE
        return response


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run pioneer_push_predictor predictor_node``."""
    rclpy.init(args=args)
    node = PredictorNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.utilities.try_shutdown()
