"""In-hand manipulation of a pen on the ADROIT hand (Kumar, Todorov & Levine 2016): two skills'
exact quadratic costs and their candidate goals.

The pen sits in the palm of :class:`ppl_ige.physics.adroit.AdroitBody` ("pen" scene); its six
degrees of freedom are the slides ``OBJTx, OBJTy, OBJTz`` and the hinges ``OBJRx, OBJRy, OBJRz``.
Reorienting it by ``(drx, dry)`` is the cost, quadratic in ``z = [x; u]``
(:class:`ppl_ige.planning.tasks.QuadraticTask`), per control step::

    l_t = w_r/2 |r - (r_0 + d)|^2 + w_p/2 |p - p_0|^2 + w_q/2 |q_hand - q_hand,0|^2
          + w_v/2 |qvel|^2 + w_u/2 |u - u_rest|^2,

with ``r`` the pen's (OBJRx, OBJRy) angles, ``p`` its position (keep it in the hand), ``q_hand``
the hand's joints and ``u_rest`` the servos' rest targets; the final cost is ``final_weight``
times the state terms. Exactly quadratic, so the learned-local-models planner uses it as is.

The second skill, :func:`pen_twirl_task`, is the report's twirl of a cylinder in the hand: spin the
pen about its own axis (the OBJRz hinge) by ``±angle`` while keeping its orientation (OBJRx,
OBJRy) and position, the same cost with the spin's term on and the reorientation's target zero.
:func:`adroit_goal_tasks` gives either skill's candidate goals and their tasks.
"""

from __future__ import annotations

import numpy as np

from ppl_ige.physics.adroit import AdroitBody
from ppl_ige.planning.tasks import QuadraticTask

__all__ = [
    "PEN_TURNS",
    "PEN_TWIRLS",
    "ADROIT_SKILLS",
    "LEARNER_OPTIONS",
    "pen_task",
    "pen_twirl_task",
    "pen_candidates",
    "adroit_goal_tasks",
]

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

PEN_TWIRLS = {"twirl+": 0.5, "twirl-": -0.5}
"""The candidate twirls: radians about the pen's own axis (OBJRz). iLQG on the true model spins it
0.51 and -0.53 rad in 0.3 s (T = 30); a full radian takes it 92 iterations and overshoots by 0.17."""

LEARNER_OPTIONS = {"init_std": 0.1, "samples_per_cluster": 100}
"""The learner's settings for the ADROIT hand (``LearnedLocalModels(**LEARNER_OPTIONS, ...)``), the two
that differ from the toy hand's. Exploration of 0.1 rad of servo target (0.2 drops the pen). And
100 pooled transitions per mixture component instead of 20: a component covers
``z = [x_t, u_t, x_t+1]`` of 144 coordinates here (34 on the toy hand), so 20 points leave its
covariance to the regularizer; with 100 (6 components from 20 pooled rollouts of 30 steps), 12
iterations measured here turned yaw- to a noise-free cost of 2.95 instead of 3.44 and pitch+ to
12.4 instead of 14.7, in half the time (4.3 s against 8.5 s)."""

ADROIT_SKILLS = ("reorient", "twirl")
"""The pen's skills: :func:`pen_task` (turn its axis) and :func:`pen_twirl_task` (spin it)."""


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


def pen_twirl_task(
    body: AdroitBody,
    twirl="twirl+",
    horizon: int = 30,
    spin_weight: float = 10.0,
    final_weight: float = 10.0,
    **weights,
) -> QuadraticTask:
    """Spin the pen about its own axis by ``twirl`` and hold it: :func:`pen_task`'s cost with
    no reorientation (its ``rotation_weight`` keeps OBJRx, OBJRy where they start) and the spin
    ``spin_weight/2 (rz - (rz_0 + angle))^2`` added.

    :param body: the ADROIT pen scene.
    :param twirl: a name of :data:`PEN_TWIRLS` or an angle (rad), nonzero and at most pi.
    :param horizon: T, control steps.
    :param spin_weight: the spin term's weight.
    :param final_weight: the final cost's factor on every state term, as in :func:`pen_task`.
    :param weights: the other weights of :func:`pen_task`.
    :returns: the task, with ``goal = (name, angle)``.
    """
    name = twirl if isinstance(twirl, str) else "custom"
    if isinstance(twirl, str):
        if twirl not in PEN_TWIRLS:
            raise ValueError(f"pen_twirl_task: unknown twirl {twirl!r}; choose from {sorted(PEN_TWIRLS)}")
        twirl = PEN_TWIRLS[twirl]
    angle = float(twirl)
    if not np.isfinite(angle) or angle == 0 or abs(angle) > np.pi:
        raise ValueError(f"pen_twirl_task: the angle must be nonzero and at most pi rad, got {twirl}")
    if not np.isfinite(spin_weight) or spin_weight <= 0:
        raise ValueError(f"pen_twirl_task: spin_weight must be positive, got {spin_weight}")
    base = pen_task(body, (0.0, 0.0), horizon=horizon, final_weight=final_weight, **weights)
    spin = _joint_indices(body, ("OBJRz",))[0]
    target, w = base.target.copy(), base.weights.copy()
    target[spin] += angle
    w[spin] = spin_weight
    wf = base.final_weights.copy()
    wf[spin] = final_weight * spin_weight
    return QuadraticTask(f"pen_{name}", body.nx, body.nu, base.horizon, target, w, wf, goal=(name, angle))


def pen_candidates(skill: str = "reorient") -> list[str]:
    """The observer's candidate goals of a skill: the names of :data:`PEN_TURNS` (``"reorient"``)
    or of :data:`PEN_TWIRLS` (``"twirl"``)."""
    if skill == "reorient":
        return list(PEN_TURNS)
    if skill == "twirl":
        return list(PEN_TWIRLS)
    raise ValueError(f"unknown ADROIT skill {skill!r}; choose from {', '.join(ADROIT_SKILLS)}")


def adroit_goal_tasks(body: AdroitBody, skill: str = "reorient", horizon: int = 30):
    """A pen skill's candidate goals and their tasks.

    :param body: the ADROIT pen scene.
    :param skill: a name of :data:`ADROIT_SKILLS`.
    :param horizon: T, control steps.
    :returns: ``(candidates, tasks)``, two lists of K.
    """
    candidates = pen_candidates(skill)
    make = pen_task if skill == "reorient" else pen_twirl_task
    return candidates, [make(body, c, horizon=horizon) for c in candidates]
