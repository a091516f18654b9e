"""``ppl-ige park``: infer which parking spot a car is heading for, frame by frame.

Simulates a noisy drive into a spot of the parking lot (report Fig. 1c), plans every spot
with the same iLQG as reaching, and prints the posterior over spots after every frame (by
enumeration of the parking model: the reaching program with a car for a body). Spots are
numbered from 0 in the scene's order (the built-in lot: 0-2 the left row, near to far;
3-5 the right row).

How long the drive takes is inferred with the spot (--timing free, the default): every spot
is planned at six durations from 0.6 to 1.6 times the scene's horizon, and the car holds in
its spot after it arrives. The car rolls in at speed, so there is no rest before the drive
(its onset is frame 0). --timing fixed is the lesion that assumes the scene's own duration;
--duration sets the simulated drive's. With --json: spots, car_start, car_start_heading,
car_start_speed, dt, frames, observed_frames, true_target, posterior (one row per frame),
timing ({model, duration_s and onset_s: {mean, interval}, arrival_s, level, grid}),
timing_s {plan, infer} and unreachable (spots whose plan stops more than 0.5 m from them,
[{goal, miss_m}]: an error unless --allow-unreachable).

With --stream (or --stream -) the car is followed online: every spot is planned first, a line
on stderr says "ready", then frames are read from standard input as they arrive (a header
centre_x,centre_y,centre_z,front_x,front_y,front_z, then one CSV row per frame, empty or NaN
cells where lost) and each is answered at once by one JSON line on stdout: {"frame",
"posterior", "map", "p_map", "seconds"}. --stream lsl:NAME reads the Lab Streaming Layer
stream NAME instead (6 channels; needs pylsl). --timing free or fixed applies.
"""

from __future__ import annotations

from ..common.cli_support import CliError, add_command
from ..common.goal_command import (
    add_inference_options,
    add_reachability_option,
    leading_goals,
    settling_line,
    timed_plan_and_infer,
    timing_line,
)
from ..common.stream import add_stream_option, check_stream_options, run_stream

CAR_COLUMNS = ("centre_x", "centre_y", "centre_z", "front_x", "front_y", "front_z")
"""The header of a drive's frames: the car's centre and front, metres."""


def register(subparsers) -> None:
    p = add_command(subparsers, "park",
                    help="infer the parking spot a car is heading for (the report's Fig. 1c)",
                    doc=__doc__, seed_help="random seed of the simulated drive",
                    plot_help="write a figure of the lot, the path and P(spot) over frames (PNG)")
    p.add_argument("--scene", metavar="FILE.json", help="parking-lot scene file (default: the built-in lot)")
    p.add_argument("--spot", type=int, metavar="N",
                   help="spot of the simulated drive, from 0 (default: drawn with --seed)")
    add_inference_options(p)
    p.add_argument("--timing", choices=("free", "fixed", "continuous"), default="free",
                   help="free (default): infer how long the drive takes, with the spot, on a grid; fixed: "
                        "the lesion that assumes the scene's own duration; continuous: any duration (needs "
                        "--method importance or smc)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="the simulated drive's duration, seconds (the nearest on the model's grid; "
                        "default the scene's own)")
    add_reachability_option(p, "spot")
    add_stream_option(p, "the car's centre and front", ",".join(CAR_COLUMNS))
    p.set_defaults(func=run)


def _summary(scene, result):
    from ppl_ige.goals import entropy

    probs, spot, timing = result["probs"], result["goal"], result["timing"]
    n = len(probs)
    x, y, th = scene.spots[spot]
    lines = [f"true spot: {spot} at ({x:.1f}, {y:.1f}) m, heading {th:.2f} rad; "
             f"{scene.n_spots} spots, {n} frames of {scene.body.dt:.2f} s",
             settling_line(probs, spot, "spot")]
    H = entropy(probs)
    marks = sorted({f for f in (0, n // 8, n // 4, 3 * n // 8, n // 2, 3 * n // 4, n - 1) if 0 <= f < n})
    lines += leading_goals(probs, marks, "spots, entropy H in nats", extra=lambda f: f"   H = {H[f]:.2f}")
    lines.append(timing_line(result["timing_summary"]))
    lines.append(f"time: plan {scene.n_spots} spots {timing['plan']:.3f} s, infer {timing['infer']:.3f} s")
    return "\n".join(lines)


def run(args) -> int:
    import numpy as np

    from ..common.cli_support import print_json, save_figure
    from .scene import ParkingScene

    try:
        scene = ParkingScene.load(args.scene) if args.scene else ParkingScene.default()
    except ValueError as e:
        raise CliError(f"--scene: {e}") from None
    check_stream_options(args)
    if args.stream is not None:
        _ = scene.body, scene.sensor
        columns = tuple(f"{s}_{a}" for s in scene.sensor.sites for a in "xyz")
        return run_stream(scene, args, columns, "spots")
    if args.spot is not None and not 0 <= args.spot < scene.n_spots:
        raise CliError(f"--spot {args.spot}: out of range, the lot's spots are 0..{scene.n_spots - 1}")
    spot = int(np.random.default_rng(args.seed).integers(scene.n_spots)) if args.spot is None else args.spot

    _ = scene.body, scene.sensor          # build the MuJoCo model and the kinematics before timing the plans
    if args.particles < 20:
        raise CliError(f"--particles must be at least 20, got {args.particles}")
    result = timed_plan_and_infer(scene, goal=spot, seed=args.seed, method=args.method,
                                  particles=args.particles, timing=args.timing, duration_s=args.duration,
                                  allow_unreachable=args.allow_unreachable)
    probs = result["probs"]

    if args.plot:
        from .plots import plot_summary

        save_figure(plot_summary, args.plot, scene, probs, spot, states=result["states"],
                    observed=result["observed"], plans=result["plans"])

    if args.json:
        print_json({
            "spots": scene.spots.tolist(),
            "car_start": [float(v) for v in scene.car_start_position()],
            "car_start_heading": float(scene.car_start[2]),
            "car_start_speed": float(scene.car_start[3]),
            "dt": float(scene.body.dt),
            "frames": int(scene.frames),
            "observed_frames": int(len(probs)),
            "true_target": spot,
            "posterior": [[float(p) for p in row] for row in probs],
            "timing": result["timing_summary"],
            "timing_s": result["timing"],
            "unreachable": result["unreachable"],
        })
    else:
        print(_summary(scene, result))
        if args.plot:
            print(f"figure: {args.plot}")
    return 0
