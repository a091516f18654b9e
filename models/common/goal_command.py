"""What the goal-inference commands (``reach``, ``park``) share: reading recorded frames,
planning every goal, simulating or reading the behaviour, inferring, and the summary table."""

from __future__ import annotations

import math
import time

from .cli_support import CliError

METHODS = ("enumerate", "importance", "smc")
"""Inference methods of a goal command: exact enumeration, importance sampling, SMC."""


def add_inference_options(p) -> None:
    """``--method`` and ``--particles`` of a goal command."""
    p.add_argument("--method", choices=METHODS, default="enumerate",
                   help="inference method: exact enumeration (default), importance sampling or SMC")
    p.add_argument("--particles", type=int, default=20000, metavar="N",
                   help="particles for --method importance or smc (default 20000)")


TIMING_MODELS = ("free", "fixed", "continuous")
"""Timing models of a goal command: onset and duration inferred on a grid (free), the
fixed-timing lesion, or inferred as continuous quantities (continuous: importance or SMC)."""
MAX_RECORDING_S = 2.5
"""The longest recording a goal command reads, seconds: the timed model's filter tables grow
with it (about 0.2 MB a frame on the reaching scene)."""


def add_timing_options(p, what: str = "movement") -> None:
    """``--timing``, and ``--duration``/``--onset`` of the simulated movement."""
    p.add_argument("--timing", choices=TIMING_MODELS, default="free",
                   help=f"free (default): infer when the {what} starts and how long it takes, with the "
                        f"goal, on a grid; fixed: the lesion that assumes it starts at frame 0 and lasts "
                        f"the scene's frames; continuous: any duration and onset (needs --method importance "
                        f"or smc)")
    p.add_argument("--duration", type=float, metavar="S",
                   help=f"the simulated {what}'s duration, seconds (the nearest on the model's grid; "
                        "default the scene's own)")
    p.add_argument("--onset", type=float, metavar="S",
                   help=f"seconds at rest before the simulated {what} (default 0)")


def add_reachability_option(p, what: str = "goal") -> None:
    """``--allow-unreachable``: infer even when a goal is out of the body's reach."""
    p.add_argument("--allow-unreachable", action="store_true",
                   help=f"infer even if a {what} is out of reach (it is marked in the JSON's "
                        f"\"unreachable\"); without it such a {what} is an error")


def unreachable_before_planning(scene) -> list[dict]:
    """Goals beyond anything the body can reach, by bounded inverse kinematics from the start pose
    (``scene.reachability()``, where the scene has one): ``[{"goal", "beyond_m"}]``."""
    import numpy as np

    if not hasattr(scene, "reachability"):
        return []
    r = scene.reachability()
    far = np.flatnonzero(~np.asarray(r.reachable))
    return [{"goal": int(k), "beyond_m": float(r.distance[k])} for k in far]


def unreached_plans(scene, plan, known=()) -> list[dict]:
    """Goals whose plan at the scene's own horizon stops farther than ``scene.miss_tolerance``
    metres from them, other than the goals in ``known``: ``[{"goal", "miss_m"}]``."""
    import numpy as np

    err = np.asarray(plan.final_error).reshape(-1)
    return [{"goal": int(k), "miss_m": float(err[k])} for k in np.flatnonzero(err > scene.miss_tolerance)
            if int(k) not in known]


def refuse_unreachable(scene, unreachable: list[dict], what: str) -> None:
    """A :class:`CliError` naming the unreachable goals (``--allow-unreachable`` infers anyway)."""
    far = [u for u in unreachable if "beyond_m" in u]
    short = [u for u in unreachable if "miss_m" in u]
    parts = []
    if far:
        parts.append(f"{what}s {[u['goal'] for u in far]} are out of reach (up to "
                     f"{max(u['beyond_m'] for u in far):.3g} m beyond what the body reaches from its start, "
                     "joints within their ranges)")
    if short:
        parts.append(f"the plans to {what}s {[u['goal'] for u in short]} stop up to "
                     f"{max(u['miss_m'] for u in short):.3g} m short (more than {scene.miss_tolerance:g} m)")
    raise CliError("; ".join(parts) + f": a posterior over {what}s the body cannot get to is meaningless; "
                   "move them, check the units (metres), or pass --allow-unreachable to infer anyway")


def max_recording_frames(scene) -> int:
    """The most frames a recording of ``scene`` may have: the scene's own ``max_recording_frames``
    where it says (a person's recordings: :data:`~ppl_ige.models.reaching.person_scene.MAX_PERSON_FRAMES`),
    else :data:`MAX_RECORDING_S` (at least the scene's frames)."""
    own = getattr(scene, "max_recording_frames", None)
    if own is not None:
        return int(own)
    return max(int(scene.frames), int(round(MAX_RECORDING_S / scene.body.dt)) + 1)


def recording_limit(scene) -> str:
    """The :func:`read_frames_csv` limit message of a timed goal command."""
    if getattr(scene, "max_recording_frames", None) is not None:
        return "the {frames} frames a recording may have"
    return f"the {{frames}} frames ({MAX_RECORDING_S:g} s of {scene.body.dt:g} s) a recording may have"


def read_frames_csv(path: str, columns: tuple, frames: int, option: str = "--observations",
                    limit: str = "the scene's {frames} frames"):
    """Read a CSV of observed frames: a header naming ``columns``, one row per frame, empty or
    NaN cells where tracking was lost. Returns an (n, len(columns)) float array, NaN where lost.

    :param limit: what ``frames`` is, for the message (``{frames}`` is filled in).
    :raises CliError: any problem of :func:`ppl_ige.validation.read_number_table` (unreadable
        or oversized file, wrong header, a row of the wrong length, a cell that is not a finite
        number, more rows than ``frames``), or no usable row.
    """
    import numpy as np

    from ppl_ige.validation import InputFileError, read_number_table

    try:
        out = read_number_table(path, columns, option, frames, limit.format(frames=frames))
    except InputFileError as e:
        raise CliError(str(e)) from None
    if not np.isfinite(out).all(-1).any():
        raise CliError(f"{option} {path}: no usable frame (every row has an empty or NaN cell)")
    return out


def finite_cell(cell: str, where: str) -> float:
    """A CSV cell as a finite number (:func:`ppl_ige.validation.number_cell`), or a
    :class:`CliError` that says ``where`` it is."""
    from ppl_ige.validation import InputFileError, number_cell

    try:
        return number_cell(cell, where)
    except InputFileError as e:
        raise CliError(str(e)) from None


def posterior_by_method(scene, observed, method: str = "enumerate", particles: int = 20000, seed: int = 0):
    """``P(goal | frames 0..t)`` (n, K) of :func:`ppl_ige.goals.goal_model` by ``method``."""
    from ppl_ige.goals import goal_model

    return _posterior(goal_model, (scene, observed), method, particles, seed).step_probs(scene.goal_name)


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


def simulated_timing(scene, grid, duration_s, onset_s) -> tuple[int, int, int]:
    """The grid's duration index nearest ``duration_s`` (None: the scene's own), the onset in frames
    (``onset_s``, None: 0) and the frames to simulate (the scene's, or enough to hold the goal
    0.3 s after arriving), checked against the grid and :data:`MAX_RECORDING_S`.

    :raises CliError: a non-finite or non-positive duration, a duration off the grid's range (by
        more than half a step), a negative onset or one after the grid's latest, an onset where
        the scene has none, or a movement longer than the longest recording.
    """
    import numpy as np

    dt = scene.body.dt
    if duration_s is None:
        j = grid.fixed_index
    else:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise CliError(f"--duration must be a positive number of seconds, got {duration_s}")
        dur_s, _ = grid.seconds()
        half_step = np.sqrt(dur_s[1] / dur_s[0]) if len(dur_s) > 1 else 1.0
        if not dur_s.min() / half_step <= duration_s <= dur_s.max() * half_step:
            raise CliError(f"--duration {duration_s:g} s is off the model's grid of durations "
                           f"({dur_s.min():.2f}-{dur_s.max():.2f} s): the model could not represent the "
                           "movement")
        j = int(np.argmin(np.abs(np.log(dur_s / duration_s))))
    onset = 0
    if onset_s is not None:
        if not (math.isfinite(onset_s) and onset_s >= 0):
            raise CliError(f"--onset must be a number of seconds >= 0, got {onset_s}")
        onset = int(round(onset_s / dt))
        if onset and grid.onsets == (0,):
            raise CliError("--onset: this scene's movement does not start from rest, so it has no onset")
        last = max(grid.onsets)
        step = (last / (len(grid.onsets) - 1)) if len(grid.onsets) > 1 else 0
        if onset > last + step / 2:
            raise CliError(f"--onset {onset_s:g} s is after the model's latest onset ({last * dt:g} s): the "
                           "model could not represent the rest before the movement")
    D = grid.durations[j]
    if duration_s is None and onset == 0:
        frames = int(scene.frames)                  # the scene's own reach, as without the timed model
    else:
        frames = max(int(scene.frames), onset + D + 1 + int(round(0.3 / dt)))
    if frames > max_recording_frames(scene):
        limit = (max_recording_frames(scene) - 1) * dt
        raise CliError(f"--duration/--onset: {onset * dt:g} s at rest and {D * dt:g} s of movement make a "
                       f"recording longer than the {limit:g} s one may have")
    return j, onset, frames


def timed_plan_and_infer(scene, observed=None, goal: int | None = None, seed: int = 0,
                         method: str = "enumerate", particles: int = 20000, timing: str = "free",
                         duration_s=None, onset_s=None, allow_unreachable: bool = False) -> dict:
    """:func:`plan_and_infer` with the timed model (``ppl_ige.goals.timing``): plan every goal at
    every duration of ``scene.timing_grid()``, simulate a movement (of ``duration_s`` after
    ``onset_s`` at rest) unless ``observed`` is given, and infer goal, duration and onset after
    every frame with the free model or (``timing="fixed"``) its fixed-timing lesion.

    Goals out of reach (:func:`unreachable_before_planning`, before any plan) or whose plans stop
    short (:func:`unreached_plans`) are a :class:`CliError` unless ``allow_unreachable``.

    :returns: :func:`plan_and_infer`'s dict plus ``"timed"`` (the plans), ``"timing_summary"``
        (:func:`ppl_ige.goals.timing.timing_summary` at the last frame) and ``"unreachable"``
        (the goals out of reach, ``[{"goal", "beyond_m" or "miss_m"}]``); ``"plans"`` are the
        scene's own plans (its horizon).
    """
    import numpy as np

    import ppl_ige as ige
    from ppl_ige.goals.timing import (
        DURATION,
        ONSET,
        continuous_timing_summary,
        plan_timed,
        timed_observations,
        timing_summary,
    )

    if timing not in TIMING_MODELS:
        raise CliError(f"--timing must be one of {TIMING_MODELS}, got {timing!r}")
    if timing == "continuous" and method == "enumerate":
        raise CliError("--timing continuous has continuous latents, which enumeration cannot list: use "
                       "--method importance or --method smc")
    check_particles(scene, method, particles, len(observed) if observed is not None else None)
    states = None
    grid = scene.timing_grid()
    if observed is None:
        j, onset, frames = simulated_timing(scene, grid, duration_s, onset_s)   # bad options before any work
    unreachable = unreachable_before_planning(scene)
    if unreachable and not allow_unreachable:
        refuse_unreachable(scene, unreachable, getattr(scene, "goal_noun", scene.goal_name))
    with ige.handlers.cache():
        t0 = time.perf_counter()
        timed = plan_timed(scene, grid)
        t_plan = time.perf_counter() - t0
        unreachable += unreached_plans(scene, timed.plans[grid.fixed_index], {u["goal"] for u in unreachable})
        if unreachable and not allow_unreachable:
            refuse_unreachable(scene, unreachable, getattr(scene, "goal_noun", scene.goal_name))
        if observed is None:
            if goal is None:
                goal = int(np.random.default_rng(seed).integers(scene.n_goals))
            observed, states = timed_observations(scene, timed, goal, j, onset, frames, seed,
                                                  return_states=True)
        t0 = time.perf_counter()
        post = timed_posterior_by_method(scene, observed, timed, timing, method, particles, seed)
        probs = post.step_probs(scene.goal_name).numpy().astype(np.float64)
        if timing == "continuous":
            summary = continuous_timing_summary(post, grid)
        elif timing == "free":
            summary = timing_summary(post.step_probs(DURATION)[-1], post.step_probs(ONSET)[-1], grid)
        else:
            d = np.eye(grid.n_durations)[grid.fixed_index]
            summary = timing_summary(d, np.eye(grid.n_onsets)[grid.onsets.index(0)], grid, model="fixed")
        t_infer = time.perf_counter() - t0
    return {"plans": timed.plans[grid.fixed_index], "timed": timed, "goal": goal, "observed": observed,
            "states": states, "probs": probs / probs.sum(-1, keepdims=True),
            "timing": {"plan": t_plan, "infer": t_infer}, "timing_summary": summary,
            "unreachable": unreachable}


PARTICLE_FRAME_BYTES = 52
"""Bytes a particle of importance sampling keeps per observed frame of the timed reaching model
(measured: ``reach --method importance`` peaked at 646 MB with 5,000 particles and 856 MB with
40,000, 6.0 KB a particle of 120 frames; SMC keeps less, 2.3 KB)."""


def check_particles(scene, method: str, particles: int, frames: int | None = None) -> None:
    """Refuse ``--particles`` whose memory (:data:`PARTICLE_FRAME_BYTES` a particle and frame,
    for ``frames`` frames, default the longest recording) would exceed the memory limit
    (:func:`ppl_ige.validation.check_memory`), before any work.

    :raises CliError: with the estimate, the limit and the most particles it allows.
    """
    from ppl_ige.validation import LimitError, check_memory

    if method == "enumerate":
        return
    n = max_recording_frames(scene) if frames is None else int(frames)
    try:
        check_memory("--particles", int(particles), PARTICLE_FRAME_BYTES * n, f"a particle of {n} frames")
    except LimitError as e:
        raise CliError(str(e)) from None


def timed_posterior_by_method(scene, observed, timed, timing: str, method: str = "enumerate",
                              particles: int = 20000, seed: int = 0):
    """The :class:`~ppl_ige.inference.Posterior` of the timed model (``timing="free"``), its
    fixed-timing lesion (``"fixed"``) or the continuous-timing model (``"continuous"``, importance
    or SMC) on ``timed`` (:func:`ppl_ige.goals.timing.plan_timed`), by ``method``."""
    from ppl_ige.goals.timing import PhaseTables, continuous_timed_goal_model, fixed_timing, timed_goal_model

    if timing == "continuous":
        phase = PhaseTables(timed, scene.sensor, scene.motion_noise)
        return _posterior(continuous_timed_goal_model, (scene, observed, timed, phase), method, particles,
                          seed)
    model = timed_goal_model if timing == "free" else fixed_timing(timed.grid, timed_goal_model)
    return _posterior(model, (scene, observed, timed), method, particles, seed)


def _posterior(model, args, method, particles, seed):
    """The :class:`~ppl_ige.inference.Posterior` of ``model(*args)`` by ``method``."""
    from ppl_ige.inference import enumerate_posterior, importance, smc

    if method == "enumerate":
        return enumerate_posterior(model, *args, max_plate_nesting=0)
    if method == "importance":
        return importance(model, *args, num_samples=particles, seed=seed, max_plate_nesting=0)
    return smc(model, *args, num_particles=particles, seed=seed, rejuvenate=True, max_plate_nesting=0)


def timing_line(summary: dict) -> str:
    """One line of a timing summary: how long the movement took and when it started."""
    d, o = summary["duration_s"], summary["onset_s"]
    if summary["model"] == "fixed":
        return f"timing: fixed (the lesion): starts at frame 0 and lasts {d['mean']:.2f} s"
    pct = int(round(100 * summary["level"]))
    if summary["grid"]["onsets_s"] == [0.0]:
        return f"timing: moves for {d['mean']:.2f} s ({pct}%: {d['interval'][0]:.2f}-{d['interval'][1]:.2f})"
    return (f"timing: moves for {d['mean']:.2f} s ({pct}%: {d['interval'][0]:.2f}-{d['interval'][1]:.2f}) "
            f"after {o['mean']:.2f} s at rest ({o['interval'][0]:.2f}-{o['interval'][1]:.2f})")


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
