"""A car for the parking domain (report Fig. 1c), built with ``mujoco.MjSpec``.

The car is a kinematic-bicycle-like rigid body on the ground plane: a chassis with three
joints (slide ``x``, slide ``y``, hinge ``yaw``, all about the chassis centre) and a steered
front wheel on a hinge ``steer``; ``nq == nv == 4``, state ``x = [x, y, yaw, steer, ẋ, ẏ,
yaw_rate, steer_rate]``. Four actuators:

==============  ====================================================================  ========
actuator        force                                                                 control
==============  ====================================================================  ========
``speed``       velocity servo along the chassis axis at the rear axle:               m/s
                ``F = k_v (u - v_long)``
``steer``       position servo on the steering hinge: ``τ = k_p (u - δ) - k_d δ̇``     rad
``rear_tire``   lateral tyre at the rear axle: ``F = -c v_lat``  (passive)            none
``front_tire``  lateral tyre at the front wheel, in the steered wheel's frame:         none
                ``F = -c v_lat``  (passive)
==============  ====================================================================  ========

The two tyres have zero gain (their controls do nothing; MuJoCo 4 still gives every actuator
a control slot, so ``nu == 4`` and the last two controls stay at 0 in a plan). With stiff
tyres (``c`` large) the no-slip constraints of the kinematic bicycle,
``v_lat(rear) = v_lat(front wheel) = 0``, hold to within a few per cent, so the yaw rate is
``ω ≈ v_rear tan(δ) / L`` (Rajamani 2012, *Vehicle Dynamics and Control*, §2.2); the stiff
damping is stable at a 0.1 s time step under MuJoCo's ``implicitfast`` integrator, which
treats actuator damping implicitly.

Tracked sites: ``centre`` (the chassis centre, at ground height) and ``front`` (the middle
of the front bumper).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from ..deprecation import warn
from ..descriptions import check_known_keys, check_positive_fields
from .world import Body

__all__ = ["CarDescription", "build_car", "car_spec", "car_body", "CAR_CONTROLS", "CAR_SITES"]

CAR_CONTROLS = ("speed", "steer", "rear_tire", "front_tire")
CAR_SITES = ("centre", "front")


@dataclass(frozen=True)
class CarDescription:
    """Dimensions and actuator constants of the car (SI units: m, kg, s, rad).

    :param length: body length (bumper to bumper).
    :param width: body width.
    :param wheelbase: distance L between the axles (centred on the chassis centre).
    :param mass: chassis mass.
    :param max_steer: steering limit (rad), also the ``steer`` control range.
    :param max_speed: forward limit of the ``speed`` control (m/s); reverse is limited to half.
    :param drive_gain: ``k_v`` of the speed servo (N per m/s).
    :param steer_gain: ``k_p`` of the steering servo (N·m per rad).
    :param steer_damping: ``k_d`` of the steering servo (N·m per rad/s).
    :param steer_armature: reflected inertia of the steering column (kg·m²).
    :param tire_damping: lateral tyre damping ``c`` (N per m/s).
    :param timestep: MuJoCo time step = one control step (s).
    """

    length: float = 4.4
    width: float = 1.8
    wheelbase: float = 2.6
    mass: float = 1500.0
    max_steer: float = 0.6
    max_speed: float = 6.0
    drive_gain: float = 3000.0
    steer_gain: float = 60.0
    steer_damping: float = 20.0
    steer_armature: float = 2.0
    tire_damping: float = 2.0e4
    timestep: float = 0.1

    def __post_init__(self):
        check_positive_fields(self, "CarDescription")
        if self.wheelbase >= self.length:
            raise ValueError("CarDescription: the wheelbase must be shorter than the car")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "CarDescription":
        check_known_keys(cls, d, "CarDescription")
        return cls(**{k: float(v) for k, v in d.items()})


def _site_actuator(spec, name, site, gear):
    a = spec.add_actuator(name=name)
    a.trntype = mujoco.mjtTrn.mjTRN_SITE
    a.target = site
    a.gear = gear
    return a


def car_spec(car: CarDescription = CarDescription(), ground_size: float = 40.0) -> mujoco.MjSpec:
    """The car (and a ground plane of half-size ``ground_size`` m) as an ``MjSpec``, to edit
    before compiling; :func:`build_car` compiles it into the body."""
    spec = mujoco.MjSpec()
    spec.modelname = "car"
    spec.compiler.degree = False
    spec.option.timestep = car.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    world = spec.worldbody
    world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[ground_size, ground_size, 0.1],
                   rgba=[0.35, 0.35, 0.38, 1], contype=0, conaffinity=0)
    world.add_light(pos=[0, 0, 30], dir=[0, 0, -1])
    half_l, half_w, half_wb = car.length / 2, car.width / 2, car.wheelbase / 2
    chassis = world.add_body(name="car", pos=[0, 0, 0])
    chassis.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    chassis.add_joint(name="y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    chassis.add_joint(name="yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    chassis.add_geom(name="chassis", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half_l, half_w, 0.45],
                     pos=[0, 0, 0.75], mass=car.mass, rgba=[0.8, 0.2, 0.15, 1], contype=0, conaffinity=0)
    chassis.add_geom(name="rear_wheels", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.35, half_w + 0.05],
                     pos=[-half_wb, 0, 0.35], quat=[np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0], mass=40.0,
                     rgba=[0.1, 0.1, 0.1, 1], contype=0, conaffinity=0)
    chassis.add_site(name="centre", pos=[0, 0, 0])
    chassis.add_site(name="front", pos=[half_l, 0, 0])
    chassis.add_site(name="rear_axle", pos=[-half_wb, 0, 0])
    wheel = chassis.add_body(name="front_wheel", pos=[half_wb, 0, 0])
    wheel.add_joint(name="steer", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                    range=[-car.max_steer, car.max_steer], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                    armature=car.steer_armature)
    wheel.add_geom(name="front_wheel", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.35, 0.12],
                   pos=[0, 0, 0.35], quat=[np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0], mass=20.0,
                   rgba=[0.1, 0.1, 0.1, 1], contype=0, conaffinity=0)
    wheel.add_site(name="front_axle", pos=[0, 0, 0])

    speed = _site_actuator(spec, "speed", "rear_axle", [1, 0, 0, 0, 0, 0])
    speed.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    speed.gainprm[0] = car.drive_gain
    speed.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    speed.biasprm[:3] = [0.0, 0.0, -car.drive_gain]
    speed.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    speed.ctrlrange = [-car.max_speed / 2, car.max_speed]

    steer = spec.add_actuator(name="steer")
    steer.trntype = mujoco.mjtTrn.mjTRN_JOINT
    steer.target = "steer"
    steer.gainprm[0] = car.steer_gain
    steer.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    steer.biasprm[:3] = [0.0, -car.steer_gain, -car.steer_damping]
    steer.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    steer.ctrlrange = [-car.max_steer, car.max_steer]

    for name, site in (("rear_tire", "rear_axle"), ("front_tire", "front_axle")):
        tire = _site_actuator(spec, name, site, [0, 1, 0, 0, 0, 0])
        tire.gainprm[0] = 0.0
        tire.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        tire.biasprm[:3] = [0.0, 0.0, -car.tire_damping]
        tire.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return spec


def build_car(
    description: CarDescription | None = None,
    *,
    start=None,
    horizon: int = 79,
    planner=None,
    name: str = "car",
    ground_size: float = 40.0,
) -> Body:
    """The car as a :class:`~ppl_ige.physics.world.Body` tracking :data:`CAR_SITES`.

    :param description: the car (default :class:`CarDescription`).
    :param start: (8,) initial state ``[x, y, yaw, steer, ẋ, ẏ, yaw_rate, steer_rate]`` (default:
        at rest at the origin, facing +x).
    :param horizon: default planning horizon T, in control steps of ``description.timestep``
        seconds (a plan has T + 1 states).
    :param planner: the planner the body names (default None: iLQG, by
        :func:`ppl_ige.planning.planner_for`).
    :param name: the body's label.
    :param ground_size: the ground plane's half-size (m).
    """
    car = CarDescription() if description is None else description
    model = car_spec(car, ground_size).compile()
    start = None if start is None else np.asarray(start, dtype=float)
    return Body(model, CAR_SITES, start=start, horizon=horizon, name=name, description={"car": car.to_dict()},
                planner=planner)


def car_body(car: CarDescription = CarDescription(), start=None, horizon: int = 79, planner=None,
             name: str = "car") -> Body:
    """Deprecated: :func:`build_car` (the same arguments, ``start`` on keyword)."""
    warn("ppl_ige.physics.car.car_body", "ppl_ige.physics.build_car")
    return build_car(car, start=start, horizon=horizon, planner=planner, name=name)
