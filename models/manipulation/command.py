"""``ppl-ige manipulate``: learn a hand skill with learned local models, then read its goal.

Learns a skill of the three-fingered hand (twirl the cylinder to a target angle, or hold a
finger pose) from its own trials: rollouts of a time-varying linear-Gaussian controller,
per-step dynamics fitted under a Gaussian-mixture prior, and KL-bounded LQG updates
(Kumar, Todorov & Levine 2016). Prints the cost of the initial controller and after each
iteration, the cost iLQG reaches on the true MuJoCo model (the reference optimum), and the
posterior over the skill's candidate goals given a fresh, noisily observed demonstration
(every candidate's skill is learned the same way; EKF likelihood, exact enumeration).
"""

from __future__ import annotations

from ..cli import CliError, add_command

TASKS = ("twirl", "hold")


MAX_ROLLOUTS = 1000
"""The most rollouts one run may make, ``samples x (iterations + 1)``: 4 iterations of the default
5 samples (25 rollouts) took 44 s here, 6 s of it start-up, about 1.9 s a rollout with its
local-model fit, so 1,000 are half an hour."""


def register(subparsers) -> None:
    p = add_command(subparsers, "manipulate",
                    help="learn a dexterous hand skill and infer its goal (the report's thrust 3)",
                    doc=__doc__, seed_help="seed of exploration and of the demonstration")
    p.add_argument(
        "--task", default="twirl", help="twirl (the cylinder) or hold (a finger pose); default twirl"
    )
    p.add_argument(
        "--iterations",
        type=int,
        default=10,
        help="learning iterations per skill (default 10; each runs --samples rollouts)",
    )
    p.add_argument("--samples", type=int, default=5, help="rollouts per iteration (default 5)")
    p.add_argument("--direction", help="twirl direction: ccw or cw (default ccw; --task twirl only)")
    p.add_argument(
        "--angle", type=float, help="twirl target angle in rad: 0.4 or 0.8 (default 0.8; --task twirl only)"
    )
    p.add_argument("--pose", help="hold pose: spread, curl or hook (default spread; --task hold only)")
    p.set_defaults(func=run)


def _task_options(args):
    """Reject options of the other task; fill in this task's defaults."""
    other = ("--pose",) if args.task == "twirl" else ("--direction", "--angle")
    given = [flag for flag in other if getattr(args, flag[2:]) is not None]
    if given:
        raise CliError(f"{' and '.join(given)}: not an option of --task {args.task}")
    args.direction = args.direction or "ccw"
    args.angle = 0.8 if args.angle is None else args.angle
    args.pose = args.pose or "spread"


def _check(args):
    if args.task not in TASKS:
        raise CliError(f"--task must be one of {', '.join(TASKS)}, got {args.task!r}")
    if args.iterations < 1 or args.iterations > 200:
        raise CliError(f"--iterations must be in 1..200, got {args.iterations} (with 0 nothing is learned: "
                       "every goal's controller is the same initial one, so no goal can be told from "
                       "another)")
    if not 1 <= args.samples <= 100:
        raise CliError(f"--samples must be in 1..100, got {args.samples}")
    rollouts = args.samples * (args.iterations + 1)
    if rollouts > MAX_ROLLOUTS:
        raise CliError(f"--iterations {args.iterations} x --samples {args.samples} make {rollouts} "
                       f"rollouts, more than {MAX_ROLLOUTS} (about 2 s a rollout with its model fit: "
                       f"{MAX_ROLLOUTS} are half an hour)")
    _task_options(args)
    if args.direction not in ("ccw", "cw"):
        raise CliError(f"--direction must be ccw or cw, got {args.direction!r}")


def run(args) -> int:
    _check(args)
    import sys
    import time
    import warnings

    import ppl_ige as ige
    from ppl_ige.physics.hand import ManipulationBody
    from ppl_ige.planning.ilqg import ILQG
    from ppl_ige.planning.local_models import LearnedLocalModels

    from . import model as M

    body = ManipulationBody()
    candidates, tasks = M.goal_tasks(body, args.task, horizon=body.horizon)
    if args.task == "twirl":
        goal = (1 if args.direction == "ccw" else -1, float(args.angle))
        if goal not in candidates:
            angles = sorted({a for _, a in candidates})
            raise CliError(f"--angle must be one of {angles} rad (the candidate goals), got {args.angle}")
        true = candidates.index(goal)
        shown = [{"direction": "ccw" if d > 0 else "cw", "angle": a} for d, a in candidates]
    else:
        if args.pose not in candidates:
            raise CliError(f"--pose must be one of {', '.join(candidates)}, got {args.pose!r}")
        true = candidates.index(args.pose)
        shown = [{"pose": p, "angles": list(M.HOLD_POSES[p])} for p in candidates]
    progress = not args.json and sys.stderr.isatty()
    planner = LearnedLocalModels(
        iterations=args.iterations, samples=args.samples, seed=args.seed, progress=progress
    )
    timing = {}
    with ige.handlers.cache():
        t0 = time.perf_counter()
        plan = ige.plan(body, tasks[true], planner=planner)
        timing["learn"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = ILQG(derivative_skip=1, warn=False)
            cold = ref(body, tasks[true])
            warm = ref(body, tasks[true], warm_start=plan.controls)
        reference = float(min(cold.cost, warm.cost))
        timing["ilqg_reference"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        sensor = M.tracking_sensor(body)
        _, observed = M.demonstrate(body, plan, sensor, seed=args.seed + 1)
        post = M.infer_goal(body, tasks, planner, sensor, observed)
        timing["goal_inference"] = time.perf_counter() - t0
    posterior = [float(p) for p in post.probs("goal")]
    costs = [float(c) for c in plan.costs]
    history = plan.history[:-1]
    out = {
        "task": args.task,
        "goal": shown[true],
        "iterations": args.iterations,
        "samples_per_iteration": args.samples,
        "rollouts": args.samples * (args.iterations + 1),
        "costs": costs,
        "reference_cost": reference,
        "kl_steps": [float(r.epsilon) for r in history],
        "goal_inference": {"candidates": shown, "true": true, "posterior": posterior},
        "timing_s": {k: round(v, 3) for k, v in timing.items()},
    }
    if args.json:
        from ..cli import print_json

        print_json(out)
        return 0
    name = (
        f"twirl {shown[true]['direction']} to {shown[true]['angle']} rad"
        if args.task == "twirl"
        else (f"hold pose {args.pose}")
    )
    print(f"{name}: {out['rollouts']} rollouts ({args.iterations} iterations x {args.samples})")
    print("cost by iteration: " + " ".join(f"{c:.3g}" for c in costs))
    if costs[0] > 0:
        print(f"learned / initial cost: {costs[-1] / costs[0]:.3f}; iLQG on the true model: {reference:.3g}")
    print("posterior over candidate goals given a noisy demonstration:")
    for i, (c, p) in enumerate(zip(shown, posterior)):
        print(f"  {'*' if i == true else ' '} {c}: {p:.3f}")
    print("timing (s): " + ", ".join(f"{k} {v:.2f}" for k, v in timing.items()))
    return 0
