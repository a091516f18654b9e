"""ppl-ige reach: infer the target of a reach, frame by frame.

Simulates a noisy reach to a target of the scene (or reads observed hand positions from a
CSV file), plans all 16 targets with iLQG, and prints the posterior over targets after every
frame (by enumeration of the reaching model). Targets are numbered row * 4 + col from 0:
row 0 nearest the body, column 0 on the left hand's side.

When the reach starts and how long it takes are inferred with the target (--timing free, the
default): every target is planned at six durations from 0.35 to 1.6 s, the hand rests before
an onset of 0 to 0.6 s and holds the target after it arrives, so a recording may run up to
2.5 s. --timing fixed is the lesion that assumes the reach starts at frame 0 and lasts the
scene's 120 frames. --duration and --onset set the simulated reach's timing.

With --json: one object with targets, hand_start, dt, frames, observed_frames, true_target,
posterior (one row of 16 probabilities per observed frame), unreachable (the targets out of the
arm's reach, [{goal, beyond_m or miss_m}]: a target out of reach is an error unless
--allow-unreachable), timing ({model, duration_s and
onset_s: {mean, interval}, arrival_s: {mean}, level, grid}: the posterior over the reach's
timing after the last frame, seconds, 90% intervals) and timing_s {plan, infer} ("plan": the
wall time to plan every target at every duration from cold in this process).

With --mjcf FILE.xml (or a scene file with an "mjcf" key) the body is your own MuJoCo
model: --site names the site (or body) that reaches, --targets a CSV (header x,y,z, one row
per target, metres, world frame) and --start optionally a CSV (a header naming joints, one
row of their positions). Targets are then numbered by their row, 0-based (--target K), every
target is checked to be within the site's reach first, and --json adds mjcf, site and
reached (per target: whether its plan got there). A user's model has the timed model too: its
plans at durations from 0.35 to 1.6 times --horizon, onsets up to half of it (--timing fixed:
the lesion of --horizon steps from frame 0).

With --body person the body is a person's hand (a point mass with muscle-like actuation,
placed from the recording): --targets names the items (header x,y,z or name,x,y,z), --units
(m, cm, mm) and --rate (frames per second) describe the recording, --up the table's up
direction (default: the normal of the items' plane), and --observations (or --stream) the
recorded hand; the posterior has one column per item. A scene file written by `ppl-ige fit
reach` (--scene person.json) holds all of these and the fitted parameters.

With --stream (or --stream -) the hand is followed online: every target is planned first, a
line on stderr says "ready", then frames are read from standard input as they arrive (a
header x,y,z, then one CSV row per frame, empty or NaN cells where lost) and each is answered
at once by one JSON line on stdout: {"frame", "posterior" (16 floats), "map", "p_map",
"seconds" (the wall time spent on the frame)}. --stream lsl:NAME reads the Lab Streaming
Layer stream NAME instead (3 channels; needs pylsl). --timing free or fixed applies. With
--goals continuous --method smc the target is anywhere on the table: a plan atlas of the
scene (iLQG on a grid of table points, built once and kept in the user's cache folder) and
--particles particles (default 2000) of an online SMC; "posterior" is then {"mean": [x, y],
"covariance", "ess"} and "map" the mean (metres), for up to the scene's 120 frames.
"""

from __future__ import annotations

from ..common.cli_support import CliError, add_command, integer_at_least
from ..common.goal_command import (
    add_inference_options,
    add_reachability_option,
    add_timing_options,
    leading_goals,
    max_recording_frames,
    read_frames_csv,
    recording_limit,
    settling_line,
    timed_plan_and_infer,
    timing_line,
)
from ..common.stream import add_stream_option, check_stream_options, run_continuous_stream, run_stream
from .person_command import add_person_options
from .records import MAX_REACH_M, check_reach_distance, reach_record


def register(subparsers) -> None:
    p = add_command(subparsers, "reach", help="infer the target of an observed reach (the report's thrust 1)",
                    doc=__doc__, seed_help="random seed of the simulated reach",
                    plot_help="write a figure of the scene and the posterior (PNG)")
    p.add_argument("--scene", metavar="FILE.json", help="scene file (default: the built-in scene)")
    p.add_argument("--target", metavar="ROW,COL",
                   help="target of the simulated reach, row and column 0..3; with a user's model (--mjcf) K, "
                        "the target's 0-based row of --targets (default: drawn with --seed)")
    p.add_argument("--observations", metavar="FILE.csv",
                   help="observed hand positions instead of a simulated reach: header x,y,z, one row per "
                        "frame, metres, in the scene's frame; empty or NaN cells where the hand was lost; "
                        "fewer rows than the reach are the reach so far; up to 2.5 s of frames")
    p.add_argument("--mjcf", metavar="FILE.xml",
                   help="your own MuJoCo model (MJCF) instead of the built-in arm; needs --site and "
                        "--targets")
    p.add_argument("--site", metavar="NAME",
                   help="with --mjcf: the site (or body) that reaches and is observed")
    p.add_argument("--targets", metavar="FILE.csv",
                   help="with --mjcf: the targets, header x,y,z, one row per target, metres, world frame; "
                        "with --body person: the items, header x,y,z or name,x,y,z, in --units")
    p.add_argument("--frame-skip", type=integer_at_least(1), metavar="N",
                   help="with --mjcf: mj_step calls per control step (default: steps of about 10 ms)")
    p.add_argument("--horizon", type=integer_at_least(1), metavar="T",
                   help="with --mjcf: control steps of a plan (default: about one second); a weak or "
                        "slow body needs more")
    p.add_argument("--start", metavar="FILE.csv",
                   help="with --mjcf: the start pose, a header naming hinge/slide joints and one row of "
                        "their positions (others keep keyframe 0 or qpos0)")
    add_inference_options(p)
    p.set_defaults(particles=None)  # 20000, or 2000 for --goals continuous (run)
    add_timing_options(p, "reach")
    add_reachability_option(p, "target")
    add_person_options(p)
    add_stream_option(p)
    p.add_argument("--goals", choices=("grid", "continuous"), default="grid",
                   help="with --stream: the scene's 16 targets (grid, default), or a target anywhere on the "
                        "table (continuous: --method smc, --particles default 2000)")
    p.set_defaults(func=run)


def parse_target(text: str) -> tuple[int, int]:
    """``"ROW,COL"`` -> (row, col), each 0..3."""
    parts = text.split(",")
    try:
        row, col = (int(p) for p in parts)
    except ValueError:
        raise CliError(f"--target must be ROW,COL with integers 0..3, got {text!r}") from None
    if not (0 <= row < 4 and 0 <= col < 4):
        raise CliError(f"--target {text}: off the 4x4 grid (rows and columns are 0..3)")
    return row, col


def _summary(scene, result, n_seen):
    from .scene import report_number, target_row_col

    probs, target, timing = result["probs"], result["goal"], result["timing"]
    n = len(probs)
    if target is not None:
        r, c = target_row_col(target)
        lines = [f"true target: {target} (row {r}, col {c}; the report's number {report_number(target)})",
                 settling_line(probs, target, "target")]
    else:
        lines = [f"observed frames: {n} ({n_seen} seen) of the scene's {scene.frames}"]
    marks = sorted({f for f in (0, n // 8, n // 4, n // 2, 3 * n // 4, n - 1) if 0 <= f < n})
    lines += leading_goals(probs, marks, "targets")
    lines.append(timing_line(result["timing_summary"]))
    lines.append(f"time: plan 16 targets {timing['plan']:.3f} s, infer {timing['infer']:.3f} s")
    return "\n".join(lines)


def _stream(scene, args) -> int:
    """``reach --stream``: the posterior over targets after each frame as it arrives."""
    if tuple(scene.sites) != ("hand",):
        raise CliError(f"--stream reads the hand's x,y,z; this scene tracks {list(scene.sites)}")
    try:
        _ = scene.body, scene.sensor
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None
    start = scene.hand_start()  # once, not per frame

    def check_row(row, where):
        far = abs(row - start).max()
        if far > MAX_REACH_M:
            raise CliError(f"{where}: a hand position {far:.3g} m from the hand's start; the frames "
                           "must be metres in the scene's frame (millimetres, or another frame?)")

    if args.goals == "continuous":
        from .continuous import scene_atlas

        return run_continuous_stream(scene, args, ("x", "y", "z"), scene_atlas, check_row=check_row)
    return run_stream(scene, args, ("x", "y", "z"), "targets", check_row=check_row)


# 81 lines: the command's one dispatch (built-in arm, --mjcf, --body person, --stream), each branch a
# call into its own module; the options checks between them are what keeps the branches apart.
def run(args) -> int:
    import os

    if args.plot and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "osmesa")      # offscreen rendering, read when mujoco is imported

    import numpy as np
    import torch

    from ..common.cli_support import print_json, save_figure
    from .mjcf_command import run_user_model, user_model_scene
    from .person_command import person_scene, run_person
    from .scene import N_TARGETS, ReachingScene, target_index

    if args.particles is None:
        args.particles = 2000 if args.goals == "continuous" else 20000
    if args.particles < 20:
        raise CliError(f"--particles must be at least 20, got {args.particles}")
    if args.goals == "continuous" and args.stream is None:
        raise CliError("--goals continuous is for --stream (a summary of the particles each frame)")
    check_stream_options(args)
    person = person_scene(args)
    if person is not None:
        return run_person(args, person)
    user_scene = user_model_scene(args)
    if user_scene is not None:
        if args.stream is not None:
            raise CliError("--stream needs the built-in arm's timed model; a user's model (--mjcf) has none")
        return run_user_model(args, user_scene)
    try:
        scene = ReachingScene.load(args.scene) if args.scene else ReachingScene.default()
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None
    if args.stream is not None:
        return _stream(scene, args)
    if args.target is not None and args.observations is not None:
        raise CliError("--target and --observations exclude each other "
                       "(an observed reach has no known target)")
    if args.observations is not None and (args.duration is not None or args.onset is not None):
        raise CliError("--duration and --onset set the simulated reach's timing; an observed reach has "
                       "its own")
    if args.particles < 20:
        raise CliError(f"--particles must be at least 20, got {args.particles}")
    target = target_index(*parse_target(args.target)) if args.target is not None else None
    observed = None
    if args.observations:
        observed = read_frames_csv(args.observations, ("x", "y", "z"), max_recording_frames(scene),
                                   limit=recording_limit(scene))
    if observed is not None and tuple(scene.sites) != ("hand",):
        raise CliError(f"--observations holds the hand's x,y,z; this scene tracks {list(scene.sites)}")
    if observed is not None:
        check_reach_distance(scene, observed)

    try:
        _ = scene.body, scene.sensor      # build the MuJoCo model and the kinematics before timing the plans
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None
    torch.broadcast_shapes((1,), (1,))    # torch imports sympy on first use: an import, not inference
    if observed is None and target is None:
        target = int(np.random.default_rng(args.seed).integers(N_TARGETS))
    result = timed_plan_and_infer(scene, observed, target, args.seed, args.method, args.particles,
                                  args.timing, args.duration, args.onset, args.allow_unreachable)
    probs, timing, observed = result["probs"], result["timing"], result["observed"]
    n_seen = int(np.isfinite(observed).all(-1).sum())

    if args.plot:
        from .plots import plot_summary

        final = None if result["states"] is None else np.asarray(result["states"])[-1, : scene.body.nq]
        save_figure(plot_summary, args.plot, scene, probs, target, final_qpos=final)

    if args.json:
        record = reach_record(scene, scene.hand_start(), probs, target, timing, result["timing_summary"])
        print_json({**record, "unreachable": result["unreachable"]})
    else:
        print(_summary(scene, result, n_seen))
        if result["unreachable"]:
            print(f"unreachable targets (--allow-unreachable): {[u['goal'] for u in result['unreachable']]}")
        if args.plot:
            print(f"figure: {args.plot}")
    return 0
