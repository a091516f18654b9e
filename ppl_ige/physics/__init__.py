"""Physics: MuJoCo bodies built with MjSpec, their rollouts and linearizations, and kinematics."""

from .arm import ArmDescription, build_arm, default_targets
from .hand import HandScene, ManipulationBody, build_hand
from .kinematics import Kinematics
from .mjcf import body_from_mjcf
from .world import Body

__all__ = [
    "Body", "Kinematics", "ArmDescription", "build_arm", "default_targets",
    "HandScene", "build_hand", "ManipulationBody", "body_from_mjcf",
]
