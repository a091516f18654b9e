"""Speed of the parking domain and of coordinated reaching.

    python benchmarks/bench_parking.py [--repeats N] [--torch-threads 1]

Prints: planning every spot of the built-in lot from cold (iLQG, first call in the process,
imports and model building excluded); one new frame's posterior update over the spots
(``TrajectoryFilter.update``); the EKF's precomputation over the plans; a whole online
inference after planning (one EKF pass, precomputation cached); enumeration of the goal
model on a whole drive (plans and precomputation cached); the wall time of
``ppl-ige park --json`` and ``ppl-ige coordinate-reach --json`` (start-up included); one
coordinated-reaching run in process. Timings are medians over ``--repeats``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np
import torch


def _median(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--torch-threads", type=int, default=1,
                    help="torch intra-op threads around the work (default 1, as the ppl-ige commands)")
    args = ap.parse_args()
    from ppl_ige.threads import torch_threads

    with torch_threads(args.torch_threads):
        return run(args)


def run(args):

    import ppl_ige as ige
    from ppl_ige import goals as G
    from ppl_ige.distributions import TrajectoryLikelihood
    from ppl_ige.models import coordination as cr
    from ppl_ige.models import parking

    scene = parking.ParkingScene.default()
    _ = scene.body, scene.sensor
    t0 = time.perf_counter()
    plans = G.plan_all_goals(scene)
    cold = time.perf_counter() - t0
    warm = _median(lambda: G.plan_all_goals(scene), args.repeats)
    y = G.synthetic_observations(scene, 4, seed=0, plans=plans)
    track = TrajectoryLikelihood(plans, scene.sensor, scene.motion_noise, frames=scene.frames)

    def one_frame():
        f = track.filter()
        for t in range(10):
            f.update(torch.as_tensor(y[t]))
    per_frame = _median(one_frame, args.repeats) / 10
    args_ekf = (plans, scene.sensor, scene.motion_noise)
    precompute = _median(lambda: TrajectoryLikelihood(*args_ekf, frames=scene.frames), args.repeats)
    with ige.handlers.cache():
        G.plan_all_goals(scene)
        online = _median(lambda: G.online_posterior(scene, y, plans), args.repeats)
        enum = _median(lambda: G.enumerated_posterior(scene, y), args.repeats)
    coord = _median(lambda: cr.coordinate(seed=0), max(1, args.repeats // 2))

    def cli(*a):
        return _median(lambda: subprocess.run(["ppl-ige", *a, "--json"], check=True, capture_output=True),
                       max(1, args.repeats // 2))
    park_cli = cli("park", "--spot", "4")
    coord_cli = cli("coordinate-reach")

    b = scene.body
    print(f"parking lot: {scene.n_spots} spots, {scene.frames} frames, car nx={b.nx} nu={b.nu}")
    print(f"plan all spots, cold (first call):       {cold:8.3f} s  (iterations {plans.iterations.tolist()})")
    print(f"plan all spots, again (median):          {warm:8.3f} s")
    print(f"one frame's posterior update ({scene.n_spots} spots):  {1e3 * per_frame:8.3f} ms")
    print(f"EKF precomputation ({scene.n_spots} plans):        {1e3 * precompute:8.3f} ms")
    print(f"online inference, whole drive (EKF cached): {1e3 * online:5.3f} ms")
    print(f"enumerate, whole drive (plans and EKF cached): {enum:6.3f} s")
    print(f"coordinate(seed=0), in process:          {coord:8.3f} s")
    print(f"ppl-ige park --spot 4 --json (wall):     {park_cli:8.3f} s")
    print(f"ppl-ige coordinate-reach --json (wall):  {coord_cli:8.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
