"""Physics: MuJoCo bodies built with MjSpec, their rollouts and linearizations, and kinematics.

Every body is built one way: a ``build_*`` function takes the body's description (a
``...Description`` dataclass; the ADROIT hand's is its scene name, a user's model its MJCF file)
and returns a :class:`Body` (a subclass where the body needs more: :class:`ManipulationBody`,
:class:`AdroitBody`).

The names load on first use (:func:`ppl_ige.lazy.lazy_exports`), so a command that uses one body
imports neither the others nor their dependencies.
"""

from ..lazy import lazy_exports

_WHERE = {
    "Body": ".world", "Kinematics": ".kinematics",
    "ArmDescription": ".arm", "build_arm": ".arm", "default_targets": ".arm",
    "CarDescription": ".car", "build_car": ".car",
    "RoomDescription": ".room", "build_room": ".room",
    "HandDescription": ".hand", "build_hand": ".hand", "ManipulationBody": ".hand",
    "AdroitBody": ".adroit", "build_adroit": ".adroit",
    "PointHandDescription": ".point_hand", "build_point_hand": ".point_hand",
    "body_from_mjcf": ".mjcf",
}

__all__ = list(_WHERE)

__getattr__, __dir__ = lazy_exports(__name__, _WHERE, renamed={"HandScene": "HandDescription"})
