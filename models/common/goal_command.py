"""What the goal-inference commands (``reach``, ``park``) share: reading recorded frames,
planning every goal, simulating or reading the behaviour, inferring, and the summary table."""

from __future__ import annotations

import math
import time

from ppl_ige.models.cli import CliError

METHODS = ("enumerate", "importance", "smc")
"""Inference methods of a goal command: exact enumeration, importance sampling, SMC."""


def add_inference_options(p) -> None:
    """``--method`` and ``--particles`` of a goal command."""
    p.add_argument("--method", choices=METHODS, default="enumerate",
                   help="inference method: exact enumeration (default), importance sampling or SMC")
    p.add_argument("--particles", type=int, default=20000, metavar="N",
                   help="particles for --method importance or smc (default 20000)")


def read_frames_csv(path: str, columns: tuple, frames: int, option: str = "--observations"):
    """Read a CSV of observed frames: a header naming ``columns``, one row per frame, empty or
    NaN cells where tracking was lost. Returns an (n, len(columns)) float array, NaN where lost.

    :raises CliError: unreadable file, wrong header, a row of the wrong length, a cell that is
        not a finite number, more rows than ``frames``, or no usable row.
    """
    import csv

    import numpy as np

    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise CliError(f"{option}: no such file {path}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CliError(f"{option}: cannot read {path}: {e}") from None
    rows = [r for r in rows if r]
    want = ",".join(columns)
    if not rows:
        raise CliError(f"{option} {path}: empty file (expected a header {want})")
    header = [c.strip().lower() for c in rows[0]]
    if header != list(columns):
        raise CliError(f"{option} {path}: the header must be {want}, got {','.join(rows[0])}")
    body = rows[1:]
    if len(body) > frames:
        raise CliError(f"{option} {path}: {len(body)} rows, more than the scene's {frames} frames")
    out = np.full((len(body), len(columns)), np.nan)
    for i, r in enumerate(body):
        if len(r) != len(columns):
            raise CliError(f"{option} {path}: row {i + 2} has {len(r)} cells, expected {len(columns)}")
        for j, cell in enumerate(r):
            cell = cell.strip()
            if cell == "" or cell.lower() == "nan":
                continue
            out[i, j] = finite_cell(cell, f"{option} {path}: row {i + 2}")
    if not np.isfinite(out).all(-1).any():
        raise CliError(f"{option} {path}: no usable frame (every row has an empty or NaN cell)")
    return out


def finite_cell(cell: str, where: str) -> float:
    """A CSV cell as a finite number, or a :class:`CliError` that says ``where`` it is."""
    try:
        v = float(cell)
    except ValueError:
        raise CliError(f"{where}: {cell.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise CliError(f"{where}: {cell.strip()!r} is not finite")
    return v


def posterior_by_method(scene, observed, method: str = "enumerate", particles: int = 20000, seed: int = 0):
    """``P(goal | frames 0..t)`` (n, K) of :func:`ppl_ige.goals.goal_model` by ``method``."""
    from ppl_ige.goals import enumerated_posterior, goal_model

    if method == "enumerate":
        return enumerated_posterior(scene, observed)
    from ppl_ige.inference import importance, smc

    if method == "importance":
        post = importance(goal_model, scene, observed, num_samples=particles, seed=seed, max_plate_nesting=0)
    else:
        post = smc(goal_model, scene, observed, num_particles=particles, seed=seed, rejuvenate=True,
                   max_plate_nesting=0)
    return post.step_probs(scene.goal_name)


def plan_and_infer(scene, observed=None, goal: int | None = None, seed: int = 0, method: str = "enumerate",
                   particles: int = 20000) -> dict:
    """Plan every goal (timed from cold), simulate a noisy run to ``goal`` unless ``observed`` is
    given (``goal`` None: drawn with ``seed``), and infer the goal after every frame.

    :returns: ``{"plans", "goal", "observed", "states" (None for observed data), "probs" (n, K)
        float64 rows summing to 1, "timing": {"plan": s, "infer": s}}``.
    """
    import numpy as np

    import ppl_ige as ige
    from ppl_ige.goals import plan_all_goals, synthetic_observations

    states = None
    with ige.handlers.cache():
        t0 = time.perf_counter()
        plans = plan_all_goals(scene)
        t_plan = time.perf_counter() - t0
        if observed is None:
            if goal is None:
                goal = int(np.random.default_rng(seed).integers(scene.n_goals))
            observed, states = synthetic_observations(scene, goal, seed, plans=plans, return_states=True)
        t0 = time.perf_counter()
        probs = posterior_by_method(scene, observed, method, particles, seed).numpy().astype(np.float64)
        t_infer = time.perf_counter() - t0
    return {"plans": plans, "goal": goal, "observed": observed, "states": states,
            "probs": probs / probs.sum(-1, keepdims=True), "timing": {"plan": t_plan, "infer": t_infer}}


def leading_goals(probs, marks, what: str = "goals", extra=None) -> list[str]:
    """Lines of the three most probable goals (called ``what``) at each frame of ``marks``, with
    ``extra(frame)`` appended to each line when given."""
    lines = [f"leading {what} (index: probability):"]
    for f in marks:
        top = probs[f].argsort()[::-1][:3]
        line = f"  frame {f:3d}: " + "  ".join(f"{k:2d}: {probs[f, k]:.3f}" for k in top)
        lines.append(line + (extra(f) if extra else ""))
    return lines


def settling_line(probs, goal: int, what: str) -> str:
    """"settles on the true <what> from frame f of n", or that the last MAP is not it."""
    from ppl_ige.goals import settling_frame

    n = len(probs)
    settle = settling_frame(probs, goal)
    if settle < n:
        return f"settles on the true {what} from frame {settle} of {n}"
    return f"the MAP {what} at the last frame is not the true one (P(true) = {probs[-1, goal]:.3f})"
