"""The ADROIT hand (Kumar, Todorov & Levine 2016) as a :class:`ppl_ige.physics.Body`.

ADROIT is a 24-DoF anthropomorphic hand driven by position servos. Its MJCF ships in the
``gymnasium-robotics`` wheel (``gymnasium_robotics/envs/assets/adroit_hand/``: the hand with a
pen, a door, a hammer, a ball to relocate); it is read from the installed package, never copied
into this repository (``pip install 'ppl-ige[adroit]'``). The package itself is not imported
(importing it registers its environments): only its files are read.

In the pen and relocate scenes every joint is a hinge or a slide (the object's six are
``OBJTx .. OBJRz``), so ``nq = nv`` and the state is ``x = [qpos, qvel]``. The controls are the
servos' joint-angle targets, one per actuated joint (the wrist's two, the fingers' and the
thumb's), within their ``ctrlrange``.

:func:`build_adroit` compiles a scene into an :class:`AdroitBody` and lets it settle under the
servos holding their rest targets, so a plan starts from rest; the body's ``u_rest`` are those
targets. The scene's MJCF file is its description (there is no dataclass to edit: the file is
gymnasium-robotics').
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np

from ..deprecation import warn
from .world import Body

__all__ = ["ADROIT_SCENES", "adroit_mjcf", "build_adroit", "AdroitBody", "FINGERTIP_SITES", "adroit_body"]

ADROIT_SCENES = {
    "pen": "adroit_pen.xml",
    "relocate": "adroit_relocate.xml",
    "door": "adroit_door.xml",
    "hammer": "adroit_hammer.xml",
}
"""The scenes of the gymnasium-robotics assets, by name."""
FINGERTIP_SITES = ("S_fftip", "S_mftip", "S_rftip", "S_lftip", "S_thtip")
"""The five fingertips' sites (first, middle, ring, little finger, thumb)."""


def adroit_mjcf(scene: str = "pen") -> Path:
    """The MJCF file of an ADROIT scene in the installed ``gymnasium-robotics`` package.

    :param scene: a name of :data:`ADROIT_SCENES`.
    :raises ValueError: an unknown scene.
    :raises ModuleNotFoundError: the package is not installed (with the command that installs it).
    """
    if scene not in ADROIT_SCENES:
        raise ValueError(f"adroit_mjcf: unknown scene {scene!r}; choose from {sorted(ADROIT_SCENES)}")
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(
            "the ADROIT hand's model ships in gymnasium-robotics, which is not installed: "
            "pip install 'ppl-ige[adroit]'"
        )
    folder = Path(list(spec.submodule_search_locations)[0]) / "envs" / "assets" / "adroit_hand"
    path = folder / ADROIT_SCENES[scene]
    if not path.is_file():
        raise ModuleNotFoundError(
            f"gymnasium-robotics is installed but has no {path}: a version with the "
            "ADROIT assets is needed (>= 1.2)"
        )
    return path


def build_adroit(
    scene: str = "pen",
    *,
    frame_skip: int = 5,
    horizon: int = 50,
    settle_steps: int = 200,
    tracked_sites=None,
    planner=None,
) -> "AdroitBody":
    """An ADROIT scene as an :class:`AdroitBody`, started at rest.

    :param scene: a name of :data:`ADROIT_SCENES`.
    :param frame_skip: ``mj_step`` calls (of the model's 2 ms) per control step; default 5, a
        10 ms control step, as gymnasium-robotics' environments.
    :param horizon: T, control steps of a plan.
    :param settle_steps: ``mj_step`` calls with the servos at their rest targets before the start.
    :param tracked_sites: what an observer sees (default the fingertips and, where the scene has
        them, the object's ends).
    :param planner: the planner the body names (default None: iLQG).
    :raises ValueError: an unknown scene, or one with ball or free joints.
    :raises ModuleNotFoundError: gymnasium-robotics is not installed.
    """
    args, kwargs = _settled_scene(scene, frame_skip, horizon, settle_steps, tracked_sites, planner)
    return AdroitBody(*args, **kwargs)


def _settled_scene(scene="pen", frame_skip=5, horizon=50, settle_steps=200, tracked_sites=None, planner=None):
    """:func:`build_adroit`'s work: the compiled scene settled at rest, as :class:`AdroitBody`'s
    arguments ``(model, tracked_sites), {scene, start, frame_skip, horizon, planner}``."""
    model = mujoco.MjModel.from_xml_path(str(adroit_mjcf(scene)))
    if model.nq != model.nv:
        raise ValueError(
            f"AdroitBody: the {scene} scene has ball or free joints (nq {model.nq} != nv "
            f"{model.nv}); the learned local models need nq = nv"
        )
    d = mujoco.MjData(model)
    d.ctrl[:] = AdroitBody.rest_targets(model)
    for _ in range(int(settle_steps)):
        mujoco.mj_step(model, d)
    start = np.concatenate([d.qpos, np.zeros(model.nv)])
    if tracked_sites is None:
        names = {model.site(i).name for i in range(model.nsite)}
        tracked_sites = FINGERTIP_SITES + tuple(s for s in ("object_top", "object_bottom") if s in names)
    return (model, tracked_sites), dict(scene=scene, start=start, frame_skip=frame_skip, horizon=horizon,
                                        planner=planner)


class AdroitBody(Body):
    """An ADROIT scene as a :class:`Body`: a MuJoCo body with the scene's name ``scene`` and the
    servos' rest targets ``u_rest``. Built by :func:`build_adroit`.

    ``AdroitBody(model, tracked_sites, *, scene, start, frame_skip=5, horizon=50, planner=None)``:
    the compiled model of the scene ``scene`` and the :class:`Body` arguments.

    The old call ``AdroitBody(scene="pen", frame_skip=5, horizon=50, settle_steps=200,
    tracked_sites=None)`` (no model first) still builds the body, with a ``DeprecationWarning``:
    use :func:`build_adroit`.
    """

    def __init__(self, *args, **kwargs):
        if not (args and isinstance(args[0], mujoco.MjModel)):
            warn("AdroitBody(scene, ...)", "ppl_ige.physics.build_adroit(scene, ...)")
            args, kwargs = _settled_scene(*args, **kwargs)
        self._setup(*args, **kwargs)

    def _setup(self, model: mujoco.MjModel, tracked_sites=(), *, scene: str, start, frame_skip: int = 5,
               horizon: int = 50, planner=None):
        super().__init__(model, tracked_sites, start=start, frame_skip=frame_skip, horizon=horizon,
                         name=f"adroit_{scene}", planner=planner)
        self.scene = scene
        self.u_rest = self.rest_targets(model)

    @staticmethod
    def rest_targets(model: mujoco.MjModel) -> np.ndarray:
        """The servos' targets that hold every actuated joint at its ``qpos0``, clipped to the
        actuators' control ranges, (nu,).

        :raises ValueError: an actuator that is not a position servo on one joint.
        """
        u = np.zeros(model.nu)
        for a in range(model.nu):
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                raise ValueError(f"AdroitBody: actuator {model.actuator(a).name!r} does not drive a joint")
            joint = model.actuator_trnid[a, 0]
            u[a] = model.qpos0[model.jnt_qposadr[joint]] / model.actuator_gear[a, 0]
        lo, hi = model.actuator_ctrlrange.T
        return np.where(model.actuator_ctrllimited.astype(bool), np.clip(u, lo, hi), u)

    def cache_key(self):
        """The body's key for ``ige.handlers.cache``: the scene and the base body's key."""
        return ("AdroitBody", self.scene, super().cache_key())


def adroit_body(scene: str = "pen", **options) -> AdroitBody:
    """Deprecated: :func:`build_adroit`."""
    warn("ppl_ige.physics.adroit.adroit_body", "ppl_ige.physics.build_adroit")
    return build_adroit(scene, **options)
