"""``ppl-ige manipulate``: learn a hand skill with learned local models, then read its goal.

Learns a skill from its own trials: rollouts of a time-varying linear-Gaussian controller,
per-step dynamics fitted under a Gaussian-mixture prior, and KL-bounded LQG updates
(Kumar, Todorov & Levine 2016). Two hands: ``--hand toy``, a three-fingered planar hand that
twirls a cylinder or holds a finger pose, and ``--hand adroit``, the 24-DoF ADROIT hand
(gymnasium-robotics' model, ``pip install 'ppl-ige[adroit]'``) that reorients a pen or twirls it
about its own axis. Prints the cost of the initial controller and after each iteration, the
cumulative trials, the cost iLQG reaches on the true MuJoCo model, and the posterior over the
skill's candidate goals given a demonstration by iLQG on the true model (a controller the
observer does not have), seen only through the fingertips and the object's marks with sensor
noise (every candidate's skill is learned the same way; EKF likelihood, exact enumeration).
"""

from __future__ import annotations

from ..common.cli_support import CliError, add_command

HAND_TASKS = {"toy": ("twirl", "hold"), "adroit": ("reorient", "twirl")}
"""Each hand's skills (``--task``); the first is the default."""
TASKS = HAND_TASKS["toy"]

MAX_ROLLOUTS = 1000
"""The most rollouts one skill may take, ``samples x (iterations + 1)``: 4 iterations of the default
5 samples (25 rollouts) took 44 s here on the toy hand, 6 s of it start-up, about 1.9 s a rollout
with its local-model fit, so 1,000 are half an hour."""

HORIZONS = {"toy": (2, 200, None), "adroit": (5, 100, 30)}
"""``--horizon`` bounds and default per hand (None: the body's own, 60 steps for the toy hand)."""

OPTIONS = {
    ("toy", "twirl"): ("--direction", "--angle"),
    ("toy", "hold"): ("--pose",),
    ("adroit", "reorient"): ("--turn",),
    ("adroit", "twirl"): ("--direction",),
}
"""The goal options each hand's task takes."""


def register(subparsers) -> None:
    p = add_command(
        subparsers,
        "manipulate",
        help="learn a dexterous hand skill and infer its goal (the report's thrust 3)",
        doc=__doc__,
        seed_help="seed of exploration and of the demonstration",
    )
    p.add_argument(
        "--hand",
        default="toy",
        help="toy (a three-fingered planar hand) or adroit (the 24-DoF ADROIT hand); default toy",
    )
    p.add_argument(
        "--task",
        help="toy: twirl (the cylinder, default) or hold (a finger pose); "
        "adroit: reorient (the pen, default) or twirl (the pen about its axis)",
    )
    p.add_argument(
        "--iterations",
        type=int,
        default=10,
        help="learning iterations per skill (default 10; each runs --samples rollouts)",
    )
    p.add_argument("--samples", type=int, default=5, help="rollouts per iteration (default 5)")
    p.add_argument(
        "--horizon", type=int, help="control steps of 10 ms per skill (default: toy 60, adroit 30)"
    )
    p.add_argument("--direction", help="twirl direction: ccw or cw (default ccw; twirl only)")
    p.add_argument(
        "--angle", type=float, help="twirl target angle in rad: 0.4 or 0.8 (default 0.8; toy twirl only)"
    )
    p.add_argument("--pose", help="hold pose: spread, curl or hook (default spread; toy hold only)")
    p.add_argument(
        "--turn", help="the pen's turn: yaw+, yaw-, pitch+ or pitch- (default yaw+; adroit reorient only)"
    )
    p.add_argument(
        "--sensor-noise",
        type=float,
        default=0.01,
        help="the observer's tracking noise, metres per coordinate (default 0.01, a depth "
        "camera's; about 0.002 for marker-based motion capture)",
    )
    p.set_defaults(func=run)


def _task_options(args):
    """Reject options of another hand or task; fill in this task's defaults."""
    mine = OPTIONS[(args.hand, args.task)]
    given = [
        flag
        for flag in ("--direction", "--angle", "--pose", "--turn")
        if flag not in mine and getattr(args, flag[2:]) is not None
    ]
    if given:
        raise CliError(f"{' and '.join(given)}: not an option of --hand {args.hand} --task {args.task}")
    args.direction = args.direction or "ccw"
    args.angle = 0.8 if args.angle is None else args.angle
    args.pose = args.pose or "spread"
    args.turn = args.turn or "yaw+"


def _check(args):
    import math

    if args.hand not in HAND_TASKS:
        raise CliError(f"--hand must be one of {', '.join(HAND_TASKS)}, got {args.hand!r}")
    tasks = HAND_TASKS[args.hand]
    args.task = args.task or tasks[0]
    if args.task not in tasks:
        raise CliError(f"--task must be one of {', '.join(tasks)} for --hand {args.hand}, got {args.task!r}")
    if args.iterations < 1 or args.iterations > 200:
        raise CliError(
            f"--iterations must be in 1..200, got {args.iterations} (with 0 nothing is learned: "
            "every goal's controller is the same initial one, so no goal can be told from "
            "another)"
        )
    if not 1 <= args.samples <= 100:
        raise CliError(f"--samples must be in 1..100, got {args.samples}")
    rollouts = args.samples * (args.iterations + 1)
    if rollouts > MAX_ROLLOUTS:
        raise CliError(
            f"--iterations {args.iterations} x --samples {args.samples} make {rollouts} "
            f"rollouts, more than {MAX_ROLLOUTS} (about 2 s a rollout with its model fit: "
            f"{MAX_ROLLOUTS} are half an hour)"
        )
    lo, hi, default = HORIZONS[args.hand]
    if args.horizon is None:
        args.horizon = default
    elif not lo <= args.horizon <= hi:
        raise CliError(
            f"--horizon must be in {lo}..{hi} control steps for --hand {args.hand}, got {args.horizon}"
        )
    if not (math.isfinite(args.sensor_noise) and 1e-5 <= args.sensor_noise <= 1.0):
        raise CliError(f"--sensor-noise must be in 1e-05..1 m, got {args.sensor_noise}")
    _task_options(args)
    if args.direction not in ("ccw", "cw"):
        raise CliError(f"--direction must be ccw or cw, got {args.direction!r}")


def _toy_skill(args):
    """The toy hand, its candidate goals (shown and as tasks) and the true goal's index."""
    from ppl_ige.physics.hand import build_hand

    from . import model as M

    body = build_hand() if args.horizon is None else build_hand(horizon=args.horizon)
    candidates, tasks = M.goal_tasks(body, args.task, horizon=body.horizon)
    if args.task == "twirl":
        goal = (1 if args.direction == "ccw" else -1, float(args.angle))
        if goal not in candidates:
            angles = sorted({a for _, a in candidates})
            raise CliError(f"--angle must be one of {angles} rad (the candidate goals), got {args.angle}")
        shown = [{"direction": "ccw" if d > 0 else "cw", "angle": a} for d, a in candidates]
        return body, tasks, shown, candidates.index(goal), f"twirl {args.direction} to {args.angle} rad"
    if args.pose not in candidates:
        raise CliError(f"--pose must be one of {', '.join(candidates)}, got {args.pose!r}")
    shown = [{"pose": p, "angles": list(M.HOLD_POSES[p])} for p in candidates]
    return body, tasks, shown, candidates.index(args.pose), f"hold pose {args.pose}"


def _adroit_skill(args):
    """The ADROIT pen, its candidate goals (shown and as tasks) and the true goal's index."""
    try:
        from ppl_ige.physics.adroit import build_adroit

        body = build_adroit("pen", horizon=args.horizon)
    except ModuleNotFoundError as e:
        raise CliError(str(e)) from None
    from . import adroit_pen as P

    candidates, tasks = P.adroit_goal_tasks(body, args.task, horizon=args.horizon)
    if args.task == "reorient":
        if args.turn not in candidates:
            raise CliError(f"--turn must be one of {', '.join(candidates)}, got {args.turn!r}")
        shown = [{"turn": c, "drx": P.PEN_TURNS[c][0], "dry": P.PEN_TURNS[c][1]} for c in candidates]
        return body, tasks, shown, candidates.index(args.turn), f"turn the pen {args.turn}"
    name = "twirl+" if args.direction == "ccw" else "twirl-"
    shown = [
        {"direction": "ccw" if P.PEN_TWIRLS[c] > 0 else "cw", "angle": abs(P.PEN_TWIRLS[c])}
        for c in candidates
    ]
    return (
        body,
        tasks,
        shown,
        candidates.index(name),
        f"twirl the pen {args.direction} by {P.PEN_TWIRLS[name]} rad",
    )


def run(args) -> int:
    _check(args)
    import sys

    from ppl_ige.planning.local_models import LearnedLocalModels

    body, tasks, shown, true, name = (_toy_skill if args.hand == "toy" else _adroit_skill)(args)
    from .adroit_pen import LEARNER_OPTIONS

    progress = not args.json and sys.stderr.isatty()
    planner = LearnedLocalModels(
        iterations=args.iterations,
        samples=args.samples,
        seed=args.seed,
        progress=progress,
        **({} if args.hand == "toy" else LEARNER_OPTIONS),
    )
    plan, reference, reading, timing = _learn_and_read(args, body, tasks, true, planner)
    out = _record(args, body, tasks, shown, true, plan, reference, reading, timing)
    if args.json:
        from ..common.cli_support import print_json

        print_json(out)
        return 0
    costs, posterior = out["costs"], out["goal_inference"]["posterior"]
    print(
        f"{args.hand} hand, {name}: {out['rollouts']} rollouts "
        f"({args.iterations} iterations x {args.samples})"
    )
    print("cost by iteration: " + " ".join(f"{c:.3g}" for c in costs))
    if costs[0] > 0:
        print(f"learned / initial cost: {costs[-1] / costs[0]:.3f}; iLQG on the true model: {reference:.3g}")
    print(
        f"posterior over candidate goals given a demonstration by iLQG (sensor noise {args.sensor_noise} m):"
    )
    for i, (c, p) in enumerate(zip(shown, posterior)):
        print(f"  {'*' if i == true else ' '} {c}: {p:.3f}")
    print("timing (s): " + ", ".join(f"{k} {v:.2f}" for k, v in timing.items()))
    return 0


def _learn_and_read(args, body, tasks, true, planner):
    """Learn the true goal's skill, plan it by iLQG on the true model (the reference cost), and
    read the goal off an iLQG demonstration seen through the tracked sites.

    :returns: the learned plan, the reference cost, the :class:`~.goal_reading.GoalReading` and
        the wall times (s) of the three steps.
    """
    import time
    import warnings

    import numpy as np

    import ppl_ige as ige
    from ppl_ige.planning.ilqg import ILQG

    from .goal_reading import SkillDemonstration, goal_reading, ilqg_demonstrations
    from .model import DEFAULT_MOTION_NOISE

    timing = {}
    with ige.handlers.cache():
        t0 = time.perf_counter()
        plan = ige.plan(body, tasks[true], planner=planner)
        timing["learn"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            T = tasks[true].horizon
            ilqg = ILQG(derivative_skip=1, warn=False)
            starts = (np.tile(body.u_rest, (T, 1)), plan.controls)
            reference = float(
                min(ige.plan(body, tasks[true], planner=ilqg, horizon=T, warm_start=s).cost for s in starts)
            )
            timing["ilqg_reference"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            # the demonstrator: iLQG's plan from the rest targets (cached above), its own gains, servo noise
            shown_demo = ilqg_demonstrations(body, [tasks[true]], 1, seed=args.seed + 1, planner=ilqg)[0]
            demo = SkillDemonstration(true, shown_demo.states, shown_demo.seed)
        reading = goal_reading(
            body,
            tasks,
            planner,
            [demo],
            [args.sensor_noise],
            motion_noise="learned" if args.hand == "adroit" else DEFAULT_MOTION_NOISE,
            seed=args.seed + 2,
        )[0]
        timing["goal_inference"] = time.perf_counter() - t0
    return plan, reference, reading, timing


def _record(args, body, tasks, shown, true, plan, reference, reading, timing) -> dict:
    """The command's JSON record (``--json``), also what the summary prints."""
    posterior = [float(p) for p in reading.posterior[0]]
    costs = [float(c) for c in plan.costs]
    history = plan.history[:-1]
    return {
        "hand": args.hand,
        "task": args.task,
        "goal": shown[true],
        "iterations": args.iterations,
        "samples_per_iteration": args.samples,
        "horizon": int(tasks[true].horizon),
        "rollouts": args.samples * (args.iterations + 1),
        "costs": costs,
        "trials": [args.samples * (i + 1) for i in range(len(costs))],
        "ilqg_cost": reference,
        "reference_cost": reference,
        "kl_steps": [float(r.epsilon) for r in history],
        "goal_inference": {
            "candidates": shown,
            "true": true,
            "posterior": posterior,
            "posterior_per_frame": [[float(p) for p in row] for row in reading.step_posteriors[0]],
            "map_settled_frame": int(reading.settled[0]),
            "demonstrator": {
                "planner": "iLQG on the true model",
                "derivative_skip": 1,
                "servo_noise": 0.02,
            },
            "observed_sites": list(body.tracked_sites),
            "sensor_noise_m": args.sensor_noise,
        },
        "timing_s": {k: round(v, 3) for k, v in timing.items()},
    }
