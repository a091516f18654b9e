"""ppl-ige reach on a user's MuJoCo model: --mjcf FILE.xml (or a scene file with an "mjcf" key).

The pipeline is the built-in reach's (plan every target, score the observed site frame by
frame with the EKF, the posterior over targets after every frame) on
:class:`~.mjcf_scene.MjcfScene`; this module reads the options and files that describe the
user's model (targets and start CSVs), checks every target is within the site's reach, and
prints the result (the ``reach`` JSON contract plus ``mjcf``, ``site`` and ``reached``).
"""

from __future__ import annotations

from ..common.cli_support import CliError
from ..common.goal_command import (
    finite_cell,
    leading_goals,
    max_recording_frames,
    read_frames_csv,
    recording_limit,
    settling_line,
    timed_plan_and_infer,
    timing_line,
)
from .records import MAX_REACH_M, reach_record

# --- a user's MuJoCo model (--mjcf, or a scene file with an "mjcf" key) ---------------------------

_MJCF_OPTIONS = ("site", "targets", "start", "frame_skip", "horizon")


def user_model_scene(args):
    """The :class:`~.mjcf_scene.MjcfScene` that --mjcf (with --site, --targets, --start) or a
    scene file with an ``"mjcf"`` key describes; None for the built-in arm."""
    from .mjcf_scene import MjcfScene, is_mjcf_scene

    given = [f"--{o.replace('_', '-')}" for o in _MJCF_OPTIONS if getattr(args, o) is not None]
    if args.mjcf is None:
        if args.scene is not None and is_mjcf_scene(_scene_json(args.scene)):
            if given:
                raise CliError(f"{', '.join(given)}: the scene file {args.scene} names its own model; "
                               "give these in the file (keys site, targets, start)")
            try:
                return MjcfScene.load(args.scene)
            except ValueError as e:
                raise CliError(f"--scene: {e}") from None
        if given:
            raise CliError(f"{', '.join(given)} {'needs' if len(given) == 1 else 'need'} --mjcf FILE.xml "
                           "(your own MuJoCo model)")
        return None
    if args.scene is not None:
        raise CliError("--scene and --mjcf exclude each other "
                       "(a scene file may name its model: key \"mjcf\")")
    missing = [f"--{o}" for o in ("site", "targets") if getattr(args, o) is None]
    if missing:
        raise CliError(f"--mjcf needs {' and '.join(missing)} (the site that reaches and a CSV of targets)")
    targets = read_targets_csv(args.targets)
    start = None if args.start is None else read_start_csv(args.start)
    try:
        return MjcfScene(mjcf=args.mjcf, site=args.site, targets=targets, start=start,
                         frame_skip=args.frame_skip, horizon=args.horizon)
    except ValueError as e:
        raise CliError(f"--mjcf: {e}") from None


def _scene_json(path: str) -> dict:
    """The JSON object of a scene file, or the --scene error the built-in scene gives."""
    from ..common.scene_files import read_scene_json

    try:
        return read_scene_json(path)
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None


def read_targets_csv(path: str):
    """The targets of a CSV file (header x,y,z, one row per target, metres): (N, 3) float array.

    :raises CliError: as :func:`read_frames_csv`, or a row with an empty or NaN cell.
    """
    import numpy as np

    from .scene_schema import MAX_TARGET_M, MAX_TARGETS

    targets = read_frames_csv(path, ("x", "y", "z"), MAX_TARGETS, option="--targets",
                              limit=f"the {MAX_TARGETS} targets a model may have (each is planned by iLQG)")
    bad = np.flatnonzero(~np.isfinite(targets).all(-1))
    if len(bad):
        raise CliError(f"--targets {path}: row {bad[0] + 2} has an empty or NaN cell; "
                       "every target needs x, y and z")
    far = np.flatnonzero(np.abs(targets).max(-1) > MAX_TARGET_M)
    if len(far):
        worst = np.abs(targets[far[0]]).max()
        raise CliError(f"--targets {path}: row {far[0] + 2} has a coordinate of {worst:.3g} m, beyond the "
                       f"{MAX_TARGET_M:g} m a target of a reach may lie from the origin (metres, world "
                       "frame: millimetres?)")
    return targets


def read_start_csv(path: str) -> dict:
    """The start pose of a CSV file: a header naming joints, then one row of their positions.

    :returns: ``{joint name: position}`` (radians for a hinge, metres for a slide).
    :raises CliError: unreadable file, no header, a repeated or empty joint name, other than
        one row of positions, a row of the wrong length, or a cell that is not a finite number.
    """
    from ppl_ige.validation import InputFileError, looks_like_names, quoted_header, read_csv_rows

    try:
        rows = [r for _, r in read_csv_rows(path, "--start", max_rows=1000)]
    except InputFileError as e:
        raise CliError(str(e)) from None
    if not rows:
        raise CliError(f"--start {path}: empty file "
                       "(expected a header naming joints, then one row of positions)")
    names = [c.strip() for c in rows[0]]
    if "" in names or len(set(names)) != len(names) or not looks_like_names(names):
        raise CliError(f"--start {path}: the header must name each joint once, got {quoted_header(rows[0])}")
    if len(rows) != 2:
        raise CliError(f"--start {path}: expected one row of positions under the header, got {len(rows) - 1}")
    if len(rows[1]) != len(names):
        raise CliError(f"--start {path}: row 2 has {len(rows[1])} cells, expected {len(names)}")
    return {name: finite_cell(cell, f"--start {path}: joint {name}") for name, cell in zip(names, rows[1])}


def parse_target_index(text: str, n: int) -> int:
    """``"K"`` -> K, a 0-based row of the targets, 0..n-1."""
    try:
        k = int(text)
    except ValueError:
        raise CliError(f"--target must be K, a target's 0-based row of the targets (0..{n - 1}), "
                       f"got {text!r}") from None
    if not 0 <= k < n:
        raise CliError(f"--target {text}: there are {n} targets, numbered 0..{n - 1}")
    return k


def _format_point(p) -> str:
    return "(" + ", ".join(f"{float(v) + 0.0:.3g}" for v in p) + ")"


def check_within_reach(scene) -> None:
    """Raise :class:`CliError` naming every target the scene's site cannot reach, with its distance."""
    import numpy as np

    r = scene.reachability()
    far = np.flatnonzero(~np.asarray(r.reachable))
    if len(far):
        misses = "; ".join(f"target {k} {_format_point(scene.targets[k])} is out of reach of site "
                           f"{scene.site!r}: {r.distance[k]:.3g} m beyond what the arm reaches" for k in far)
        raise CliError(f"{misses} (with its actuated joints within their limits, from the start pose; "
                       f"tolerance {r.tolerance:g} m): move the target or check its units "
                       "(metres, world frame)")


def _read_site_observations(path: str, scene):
    """Observed site positions of a CSV (as --observations of the built-in scene), (n, 3), NaN where lost."""
    import numpy as np

    observed = read_frames_csv(path, ("x", "y", "z"), max_recording_frames(scene),
                               limit=recording_limit(scene))
    start = scene.site_start()
    limit = max(MAX_REACH_M, 2.0 * float(np.linalg.norm(scene.targets - start, axis=-1).max()))
    seen = observed[np.isfinite(observed).all(-1)]
    far = np.abs(seen - start).max()
    if far > limit:
        raise CliError(f"--observations: a site position {far:.3g} m from the site's start; the file must "
                       "hold metres in the model's world frame (millimetres, or another frame?)")
    return observed


def _user_model_summary(scene, result, n_seen, reached) -> str:
    probs, target, timing = result["probs"], result["goal"], result["timing"]
    n, k = probs.shape
    lines = [f"model: {scene.mjcf}, site {scene.site!r}, {k} targets, {scene.frames} frames of "
             f"{scene.body.dt:g} s"]
    if target is not None:
        lines += [f"true target: {target} {_format_point(scene.targets[target])}",
                  settling_line(probs, target, "target")]
    else:
        lines.append(f"observed frames: {n} ({n_seen} seen) of the scene's {scene.frames}")
    marks = sorted({f for f in (0, n // 8, n // 4, n // 2, 3 * n // 4, n - 1) if 0 <= f < n})
    lines += leading_goals(probs, marks, "targets")
    if reached is not None and not all(reached):
        lines.append(f"plans that stop short of their target: {[i for i, r in enumerate(reached) if not r]}")
    lines.append(timing_line(result["timing_summary"]))
    lines.append(f"time: plan {k} targets {timing['plan']:.3f} s, infer {timing['infer']:.3f} s")
    return "\n".join(lines)


def run_user_model(args, scene) -> int:
    """``reach`` on a user's MuJoCo model: check, plan every target, simulate or read, infer, report."""
    import numpy as np
    import torch

    from ..common.cli_support import print_json, save_figure

    if args.target is not None and args.observations is not None:
        raise CliError("--target and --observations exclude each other "
                       "(an observed reach has no known target)")
    if args.particles < 20:
        raise CliError(f"--particles must be at least 20, got {args.particles}")
    try:
        _ = scene.body, scene.sensor      # load and compile the model, build its kinematics
    except ValueError as e:
        raise CliError(f"{'--scene' if args.scene else '--mjcf'}: {e}") from None
    target = None if args.target is None else parse_target_index(args.target, scene.n_targets)
    observed = None if args.observations is None else _read_site_observations(args.observations, scene)
    check_within_reach(scene)
    torch.broadcast_shapes((1,), (1,))    # torch imports sympy on first use: an import, not inference
    if observed is None and target is None:
        target = int(np.random.default_rng(args.seed).integers(scene.n_targets))
    result = timed_plan_and_infer(scene, observed, target, args.seed, args.method, args.particles,
                                  args.timing, args.duration, args.onset, allow_unreachable=True)
    probs, timing, observed = result["probs"], result["timing"], result["observed"]
    reached = getattr(result["plans"], "reached", None)
    reached = None if reached is None else [bool(v) for v in np.asarray(reached).reshape(-1)]

    if args.plot:
        from .mjcf_scene import plot_posterior

        save_figure(plot_posterior, args.plot, probs, target, dt=scene.body.dt)
    if args.json:
        record = reach_record(scene, scene.site_start(), probs, target, timing, result["timing_summary"])
        print_json({**record, "mjcf": scene.mjcf, "site": scene.site, "reached": reached})
    else:
        print(_user_model_summary(scene, result, int(np.isfinite(observed).all(-1).sum()), reached))
        if args.plot:
            print(f"figure: {args.plot}")
    return 0
