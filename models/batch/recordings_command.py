"""``ppl-ige batch reach|park``: score every recording of a folder or glob, one row per recording.

Each recording is a CSV as ``reach --observations`` reads it: a header (``x,y,z`` for the
arm's hand; ``centre_x,centre_y,centre_z,front_x,front_y,front_z`` for the car's two tracked
points), one row per frame, metres in the scene's frame, empty or NaN cells where tracking
was lost. The plans to every goal are computed once per run (not per recording) and
shared by the workers; every recording's posterior ``P(goal | frames 0..t)`` is the
``reach`` command's (the timed model by default, ``--timing fixed`` its fixed-timing
lesion, as ``reach --timing``). A file that cannot be scored gets a row with its ``error`` and
the rest still run.
"""

from __future__ import annotations

import glob
import os
from pathlib import Path

from ..common.cli_support import CliError, output_file
from ..common.goal_command import add_inference_options
from .runner import Table, add_run_options, print_summary, run_items

SUMMARY_COLUMNS = ("file", "frames", "frames_seen", "map_goal", "p_map_goal", "settling_frame")
"""The summary table's first columns; then ``p_goal_0 .. p_goal_{K-1}`` (the final posterior) and
``error``."""

PER_FRAME_COLUMNS = ("file", "frame", "goal", "p")
"""The long table of ``--per-frame``: P(goal | frames 0..frame) of every recording."""


def register_batch(subparsers, add_command) -> None:
    """Add ``batch reach`` and ``batch park``."""
    for body, what in (("reach", "reaches of the arm (or a --scene with your own model)"),
                       ("park", "drives of the car in the parking lot")):
        p = add_command(subparsers, body, help=f"score recorded {what}", doc=__doc__,
                        seed_help="the run's seed (each recording's is derived from it and the file name; "
                                  "used by --method importance and smc)",
                        json_help="print one JSON object summarizing the run")
        p.add_argument("--observations", metavar="DIR|GLOB", required=True,
                       help="a folder (its *.csv files) or a glob pattern of recordings (quote it)")
        p.add_argument("--scene", metavar="FILE.json", help="scene file (default: the built-in scene)")
        p.add_argument("--per-frame", metavar="FILE.csv", type=output_file(".csv", (".csv",)),
                       help="also write the long table: file, frame, goal, p (every frame's posterior)")
        add_inference_options(p)
        p.add_argument("--timing", choices=("free", "fixed"), default="free",
                       help="free (default): the timed model, as reach and park use it (onset and "
                            "duration inferred; recordings up to 2.5 s, or a person's scene's 300 frames); "
                            "fixed: its fixed-timing lesion")
        add_run_options(p, "the summary table: one row per recording")
        p.set_defaults(func=run, body=body)


def find_recordings(spec: str) -> list[str]:
    """The CSV files a ``--observations`` names: a folder's ``*.csv`` (sorted), or a glob's
    matches (sorted; ``**`` recurses), or one file.

    :raises CliError: nothing matches.
    """
    if os.path.isdir(spec):
        found = sorted(str(p) for p in Path(spec).glob("*.csv") if p.is_file())
        if not found:
            raise CliError(f"--observations: the folder {spec} holds no .csv file")
        return found
    found = sorted(p for p in glob.glob(spec, recursive=True) if os.path.isfile(p))
    if not found:
        raise CliError(f"--observations: no file matches {spec}")
    return found


def _scene(args):
    from ..reaching.mjcf_scene import MjcfScene, is_mjcf_scene
    from ..reaching.person_scene import PersonScene, is_person_scene
    from .recordings import scene_description

    try:
        if args.body == "park":
            from ..parking.scene import ParkingScene

            scene = ParkingScene.load(args.scene) if args.scene else ParkingScene.default()
            return scene_description("park", scene)
        from ..common.scene_files import read_scene_json
        from ..reaching.scene import ReachingScene

        d = read_scene_json(args.scene) if args.scene else None
        if d is not None and is_mjcf_scene(d):
            return scene_description("reach-mjcf", MjcfScene.load(args.scene))
        if d is not None and is_person_scene(d):
            return scene_description("reach-person", PersonScene.load(args.scene))
        scene = ReachingScene.load(args.scene) if args.scene else ReachingScene.default()
        return scene_description("reach", scene)
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None


def summary_rows(n_goals: int):
    """``rows(result)`` of the summary table (:data:`SUMMARY_COLUMNS`, the final posterior, error)."""
    from ppl_ige.goals import settling_frame

    def rows(result):
        row = {"file": result.key, "error": result.error}
        if result.ok:
            probs = result.value["probs"]
            final = probs[-1]
            best = int(final.argmax())
            row.update(frames=len(probs), frames_seen=result.value["frames_seen"], map_goal=best,
                       p_map_goal=float(final[best]), settling_frame=settling_frame(probs, best))
            row.update({f"p_goal_{k}": float(p) for k, p in enumerate(final)})
        return [row]

    return rows


def per_frame_rows(result) -> list[dict]:
    """``rows(result)`` of the long table: one per (frame, goal); none for a failed recording."""
    if not result.ok:
        return []
    return [{"file": result.key, "frame": t, "goal": k, "p": float(p)}
            for t, row in enumerate(result.value["probs"]) for k, p in enumerate(row)]


def run(args) -> int:
    from ppl_ige.parallel import Shared

    from .recordings import TIMED_KINDS, plan_store, scene_from_description, score_recording

    if args.particles < 20:
        raise CliError(f"--particles must be at least 20, got {args.particles}")
    if args.per_frame and os.path.abspath(args.per_frame) == os.path.abspath(args.out):
        raise CliError("--per-frame and --out must be different files")
    description = _scene(args)
    try:
        n_goals = scene_from_description(description).n_goals
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None
    files = find_recordings(args.observations)
    timing = args.timing if description[0] in TIMED_KINDS else None
    plans = Shared(plan_store, description, timing)
    columns = SUMMARY_COLUMNS + tuple(f"p_goal_{k}" for k in range(n_goals)) + ("error",)
    table = Table(args.out, columns, "file", summary_rows(n_goals))
    long = Table(args.per_frame, PER_FRAME_COLUMNS, "file", per_frame_rows) if args.per_frame else None
    run_info = {"scene": description[1], "method": args.method, "seed": args.seed, "timing": timing,
                "particles": args.particles if args.method != "enumerate" else None}
    summary = run_items(args, f"batch {args.body}", score_recording, [(description, f, plans) for f in files],
                        files, table, run=run_info, long=long,
                        kwargs={"method": args.method, "particles": args.particles, "timing": timing},
                        desc="recordings")
    return print_summary(summary, args.json)
