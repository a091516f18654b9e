"""ppl-ige reach: infer the target of a reach, frame by frame.

Simulates a noisy reach to a target of the scene (or reads observed hand positions from a
CSV file), plans all 16 targets with iLQG, and prints the posterior over targets after every
frame (by enumeration of the reaching model). Targets are numbered row * 4 + col from 0:
row 0 nearest the body, column 0 on the left hand's side. With --json: one object with
targets, hand_start, dt, frames, observed_frames, true_target, posterior (one row of 16
probabilities per observed frame) and timing_s {plan, infer} ("plan": the wall time to plan
all 16 targets from cold in this process).
"""

from __future__ import annotations

import math

from ..cli import CliError, add_command

METHODS = ("enumerate", "importance", "smc")
MAX_REACH_M = 2.0
"""Observed hand positions farther than this (in any coordinate) from the hand's start are not a
reach of this scene."""


def register(subparsers) -> None:
    p = add_command(subparsers, "reach", help="infer the target of an observed reach (the report's thrust 1)",
                    doc=__doc__, seed_help="random seed of the simulated reach",
                    plot_help="write a figure of the scene and the posterior (PNG)")
    p.add_argument("--scene", metavar="FILE.json", help="scene file (default: the built-in scene)")
    p.add_argument("--target", metavar="ROW,COL",
                   help="target of the simulated reach, row and column 0..3 (default: drawn with --seed)")
    p.add_argument("--observations", metavar="FILE.csv",
                   help="observed hand positions instead of a simulated reach: header x,y,z, one row per "
                        "frame, metres, in the scene's frame; empty or NaN cells where the hand was lost; "
                        "fewer rows than the scene's frames are the reach so far")
    p.add_argument("--method", choices=METHODS, default="enumerate",
                   help="inference method: exact enumeration (default), importance sampling or SMC")
    p.add_argument("--particles", type=int, default=20000, metavar="N",
                   help="particles for --method importance or smc (default 20000)")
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


def read_observations(path: str, frames: int):
    """Read the CSV of observed hand positions: (n, 3) float array, NaN where lost."""
    import csv

    import numpy as np

    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise CliError(f"--observations: no such file {path}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CliError(f"--observations: cannot read {path}: {e}") from None
    rows = [r for r in rows if r]
    if not rows:
        raise CliError(f"--observations {path}: empty file (expected a header x,y,z)")
    header = [c.strip().lower() for c in rows[0]]
    if header != ["x", "y", "z"]:
        raise CliError(f"--observations {path}: the header must be x,y,z, got {','.join(rows[0])}")
    body = rows[1:]
    if len(body) > frames:
        raise CliError(f"--observations {path}: {len(body)} rows, more than the scene's {frames} frames")
    out = np.full((len(body), 3), np.nan)
    for i, r in enumerate(body):
        if len(r) != 3:
            raise CliError(f"--observations {path}: row {i + 2} has {len(r)} cells, expected 3")
        for j, cell in enumerate(r):
            cell = cell.strip()
            if cell == "" or cell.lower() == "nan":
                continue
            try:
                v = float(cell)
            except ValueError:
                raise CliError(f"--observations {path}: row {i + 2}: {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise CliError(f"--observations {path}: row {i + 2}: {cell!r} is not finite")
            out[i, j] = v
    if not np.isfinite(out).all(-1).any():
        raise CliError(f"--observations {path}: no usable frame (every row has an empty or NaN cell)")
    return out


def _summary(scene, probs, true_target, timing, n_seen):
    from .model import report_number, settling_frame, target_row_col

    lines = []
    n = len(probs)
    if true_target is not None:
        r, c = target_row_col(true_target)
        lines.append(f"true target: {true_target} (row {r}, col {c}; "
                     f"the report's number {report_number(true_target)})")
        settle = settling_frame(probs, true_target)
        lines.append(f"settles on the true target from frame {settle} of {n}" if settle < n
                     else "the MAP target at the last frame is not the true one "
                          f"(P(true) = {probs[-1, true_target]:.3f})")
    else:
        lines.append(f"observed frames: {n} ({n_seen} seen) of the scene's {scene.frames}")
    marks = sorted({f for f in (0, n // 8, n // 4, n // 2, 3 * n // 4, n - 1) if 0 <= f < n})
    lines.append("leading targets (index: probability):")
    for f in marks:
        top = probs[f].argsort()[::-1][:3]
        lines.append(f"  frame {f:3d}: " + "  ".join(f"{k:2d}: {probs[f, k]:.3f}" for k in top))
    lines.append(f"time: plan 16 targets {timing['plan']:.3f} s, infer {timing['infer']:.3f} s")
    return "\n".join(lines)


def _infer(reaching, scene, observed, args):
    """(n, 16) P(target | frames 0..t) by the chosen method, all on the same Pyro model."""
    if args.method == "enumerate":
        return reaching.infer_enumerate(scene, observed)
    from ppl_ige.inference import importance, smc

    if args.method == "importance":
        post = importance(reaching.reaching_model, scene, observed, num_samples=args.particles,
                          seed=args.seed, max_plate_nesting=0)
    else:
        post = smc(reaching.reaching_model, scene, observed, num_particles=args.particles,
                   seed=args.seed, rejuvenate=True, max_plate_nesting=0)
    return post.step_probs("goal")


def run(args) -> int:
    import os
    import time

    if args.plot and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "osmesa")      # offscreen rendering, read when mujoco is imported

    import numpy as np
    import torch

    import ppl_ige as ige

    from ..cli import print_json
    from . import model as reaching

    try:
        scene = reaching.ReachingScene.load(args.scene) if args.scene else reaching.ReachingScene.default()
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None
    if args.target is not None and args.observations is not None:
        raise CliError("--target and --observations exclude each other "
                       "(an observed reach has no known target)")
    if args.particles < 20:
        raise CliError(f"--particles must be at least 20, got {args.particles}")
    target = reaching.target_index(*parse_target(args.target)) if args.target is not None else None
    observed = read_observations(args.observations, scene.frames) if args.observations else None
    if observed is not None and tuple(scene.sites) != ("hand",):
        raise CliError(f"--observations holds the hand's x,y,z; this scene tracks {list(scene.sites)}")
    if observed is not None:
        seen = observed[np.isfinite(observed).all(-1)]
        far = np.abs(seen - scene.hand_start()).max()
        if far > MAX_REACH_M:
            raise CliError(f"--observations: a hand position {far:.3g} m from the hand's start; the file "
                           "must hold metres in the scene's frame (millimetres, or another frame?)")

    try:
        _ = scene.body, scene.sensor      # build the MuJoCo model and the kinematics before timing the plans
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None
    torch.broadcast_shapes((1,), (1,))    # torch imports sympy on first use: an import, not inference
    with ige.handlers.cache():
        t0 = time.perf_counter()
        plans = reaching.plan_all_targets(scene)
        t_plan = time.perf_counter() - t0
        if observed is None:
            if target is None:
                target = int(np.random.default_rng(args.seed).integers(reaching.N_TARGETS))
            observed = reaching.synthetic_reach(scene, target, args.seed, plans=plans)
        t0 = time.perf_counter()
        probs = _infer(reaching, scene, observed, args).numpy()
        t_infer = time.perf_counter() - t0
    timing = {"plan": t_plan, "infer": t_infer}
    n_seen = int(np.isfinite(observed).all(-1).sum())

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from .plots import plot_summary

        final = np.asarray(plans[target].states)[-1, : scene.body.nq] if target is not None else None
        try:
            plot_summary(scene, probs, target, final_qpos=final, path=args.plot)
        except OSError as e:
            raise CliError(f"--plot: cannot write {args.plot}: {e}") from None

    if args.json:
        print_json({
            "targets": scene.targets.tolist(),
            "hand_start": [float(v) for v in scene.hand_start()],
            "dt": float(scene.body.dt),
            "frames": int(scene.frames),
            "observed_frames": int(len(probs)),
            "true_target": target,
            "posterior": [[float(p) for p in row / row.sum()] for row in probs.astype(np.float64)],
            "timing_s": timing,
        })
    else:
        print(_summary(scene, probs, target, timing, n_seen))
        if args.plot:
            print(f"figure: {args.plot}")
    return 0
