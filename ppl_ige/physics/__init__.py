"""Physics: MuJoCo bodies built with MjSpec, their rollouts and linearizations, and kinematics.

Every body is built one way: a ``build_*`` function takes the body's description (a
``...Description`` dataclass; the ADROIT hand's is its scene name, a user's model its MJCF file)
and returns a :class:`Body` (a subclass where the body needs more: :class:`ManipulationBody`,
:class:`AdroitBody`).
"""

from ..deprecation import renamed_exports
from .adroit import AdroitBody, build_adroit
from .arm import ArmDescription, build_arm, default_targets
from .car import CarDescription, build_car
from .hand import HandDescription, ManipulationBody, build_hand
from .kinematics import Kinematics
from .mjcf import body_from_mjcf
from .point_hand import PointHandDescription, build_point_hand
from .room import RoomDescription, build_room
from .world import Body

__all__ = [
    "Body", "Kinematics",
    "ArmDescription", "build_arm", "default_targets",
    "CarDescription", "build_car",
    "RoomDescription", "build_room",
    "HandDescription", "build_hand", "ManipulationBody",
    "AdroitBody", "build_adroit",
    "PointHandDescription", "build_point_hand",
    "body_from_mjcf",
]


__getattr__ = renamed_exports(__name__, {"HandScene": "HandDescription"}, globals())
