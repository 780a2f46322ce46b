"""The simulated world (pure core, MuJoCo): objects, the Pioneer, push rollouts, the camera."""

from pioneer_push_predictor.sim.errors import ObjectFileError, SimError, SimulationError
from pioneer_push_predictor.sim.objects import (
    ObjectSpec,
    ObjectType,
    convex_pieces,
    library,
    load_object,
    parse_object,
    rounded_polygon,
)
from pioneer_push_predictor.sim.placement import (
    Face,
    contact_faces,
    robot_pose_for_contact,
    view_distance,
    viewing_pose,
)
from pioneer_push_predictor.sim.world import (
    CONTROL_DT,
    DEFAULT_FRICTION_RANGE,
    PushResult,
    World,
)

__all__ = [
    "CONTROL_DT",
    "DEFAULT_FRICTION_RANGE",
    "Face",
    "ObjectFileError",
    "ObjectSpec",
    "ObjectType",
    "PushResult",
    "SimError",
    "SimulationError",
    "World",
    "contact_faces",
    "convex_pieces",
    "library",
    "load_object",
    "parse_object",
    "robot_pose_for_contact",
    "rounded_polygon",
    "view_distance",
    "viewing_pose",
]
