"""In-hand reorientation of a pen on the ADROIT hand (Kumar, Todorov & Levine 2016): the skill's
exact quadratic cost and its candidate goals.

The pen sits in the palm of :class:`ppl_ige.physics.adroit.AdroitBody` ("pen" scene); its six
degrees of freedom are the slides ``OBJTx, OBJTy, OBJTz`` and the hinges ``OBJRx, OBJRy, OBJRz``.
Reorienting it by ``(drx, dry)`` is the cost, quadratic in ``z = [x; u]``
(:class:`ppl_ige.planning.tasks.QuadraticTask`), per control step

    l_t = w_r/2 |r - (r_0 + d)|^2 + w_p/2 |p - p_0|^2 + w_q/2 |q_hand - q_hand,0|^2
          + w_v/2 |qvel|^2 + w_u/2 |u - u_rest|^2,

with ``r`` the pen's (OBJRx, OBJRy) angles, ``p`` its position (keep it in the hand), ``q_hand``
the hand's joints and ``u_rest`` the servos' rest targets; the final cost is ``final_weight``
times the state terms. Exactly quadratic, so the learned-local-models planner uses it as is.
"""

from __future__ import annotations

import numpy as np

from ppl_ige.physics.adroit import AdroitBody
from ppl_ige.planning.tasks import QuadraticTask

__all__ = ["PEN_TURNS", "pen_task", "pen_candidates"]

PEN_TURNS = {
    "yaw+": (0.3, 0.0),
    "yaw-": (-0.3, 0.0),
    "pitch+": (0.0, 0.3),
    "pitch-": (0.0, -0.3),
}
"""The candidate reorientations of the pen, ``(drx, dry)`` radians about the OBJRx and OBJRy
hinges. At the start the pen lies along world x; OBJRx turns about the vertical (its axis is
-z: yaw, +0.3 swings the tip towards -y), OBJRy about y (pitch, +0.3 dips the tip), and OBJRz
spins the pen about its own axis, which the cost leaves free."""


def _joint_indices(body: AdroitBody, names) -> list[int]:
    model = body.model
    out = []
    for n in names:
        j = model.joint(n).id
        out.append(int(model.jnt_qposadr[j]))
    return out


def pen_task(
    body: AdroitBody,
    turn="yaw+",
    horizon: int = 40,
    rotation_weight: float = 10.0,
    position_weight: float = 100.0,
    posture_weight: float = 0.01,
    velocity_weight: float = 0.001,
    control_weight: float = 0.01,
    final_weight: float = 10.0,
) -> QuadraticTask:
    """The task of turning the pen by ``turn`` and holding it there (module docstring).

    :param body: the ADROIT pen scene.
    :param turn: a name of :data:`PEN_TURNS` or a ``(drx, dry)`` pair, radians.
    :param horizon: T, control steps (of ``body.dt``).
    :returns: the task, with ``goal = (name, drx, dry)``.
    :raises ValueError: a body of another scene, an unknown turn, or a non-finite pair.
    """
    if getattr(body, "scene", None) != "pen":
        raise ValueError("pen_task: the body must be AdroitBody('pen')")
    name = turn if isinstance(turn, str) else "custom"
    if isinstance(turn, str):
        if turn not in PEN_TURNS:
            raise ValueError(f"pen_task: unknown turn {turn!r}; choose from {sorted(PEN_TURNS)}")
        turn = PEN_TURNS[turn]
    turn = np.asarray(turn, float)
    if turn.shape != (2,) or not np.isfinite(turn).all():
        raise ValueError("pen_task: a turn is a (drx, dry) pair of finite angles")
    if int(horizon) != horizon or horizon < 1:
        raise ValueError(f"pen_task: horizon must be an integer >= 1, got {horizon}")
    nq, nx, nu = body.nq, body.nx, body.nu
    rot = _joint_indices(body, ("OBJRx", "OBJRy"))
    pos = _joint_indices(body, ("OBJTx", "OBJTy", "OBJTz"))
    target = np.concatenate([body.start, body.u_rest])
    target[rot] += turn
    target[nq:nx] = 0.0
    w = np.zeros(nx + nu)
    w[:nq] = posture_weight
    w[pos] = position_weight
    w[rot] = rotation_weight
    w[_joint_indices(body, ("OBJRz",))] = 0.0  # the pen's spin about its own axis is free
    w[nq:nx] = velocity_weight
    w[nx:] = control_weight
    wf = final_weight * w[:nx]
    return QuadraticTask(f"pen_{name}", nx, nu, int(horizon), target, w, wf, goal=(name, *map(float, turn)))


def pen_candidates() -> list[str]:
    """The names of :data:`PEN_TURNS`: the observer's candidate goals."""
    return list(PEN_TURNS)
