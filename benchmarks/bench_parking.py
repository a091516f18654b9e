"""Speed of the parking domain and of coordinated reaching.

    python benchmarks/bench_parking.py [--repeats N] [--torch-threads 1]

Prints: planning every spot of the built-in lot from cold (iLQG, first call in the process,
imports and model building excluded); one new frame's posterior update over the spots
(``TrajectoryFilter.update``); the EKF's precomputation over the plans; a whole online
inference after planning (one EKF pass, precomputation cached); enumeration of the goal
model on a whole drive (plans and precomputation cached); the wall time of
``ppl-ige park --json`` and ``ppl-ige coordinate-reach --json`` (start-up included); one
coordinated-reaching run in process. Timings are medians over ``--repeats`` (the commands and the
coordinated run: over ``max(3, repeats // 2)``), and beside each, median (min-max) of wall and CPU
(a command's CPU: the child process's user + system). Baselines of the same run: the online
inference (one EKF pass) for ``enumerate``, timed after each enumeration, paired; a fresh process
that imports torch, Pyro and MuJoCo after each run of a command, paired. The cold plan is the
first call in the process: one figure a run.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

import numpy as np
import torch


def _timings(fn, repeats):
    """Wall and process CPU seconds of ``repeats`` calls of ``fn``."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return np.array(walls), np.array(cpus)


def _child(cmd):
    """Run ``cmd``: its wall seconds and CPU seconds (the child's user + system)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def _spread(v, scale=1.0, digits=3):
    v = np.asarray(v) * scale
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


BARE = [sys.executable, "-c", "import torch, pyro, mujoco"]
"""The commands' baseline, run after each of their runs: a fresh process importing torch, Pyro, MuJoCo."""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--torch-threads", type=int, default=1,
                    help="torch intra-op threads around the work (default 1, as the ppl-ige commands)")
    ap.add_argument("--cli-timing", default="free", choices=("free", "fixed"),
                    help="park's --timing (default free, the command's: every spot at 6 durations)")
    args = ap.parse_args()
    from ppl_ige.threads import torch_threads

    with torch_threads(args.torch_threads):
        return run(args)


def run(args):
    load0 = f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average at the start " + \
        " ".join(f"{x:.1f}" for x in os.getloadavg())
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
    warm = _timings(lambda: G.plan_all_goals(scene), args.repeats)
    y = G.synthetic_observations(scene, 4, seed=0, plans=plans)
    track = TrajectoryLikelihood(plans, scene.sensor, scene.motion_noise, frames=scene.frames)

    def one_frame():
        f = track.filter()
        for t in range(10):
            f.update(torch.as_tensor(y[t]))
    per_frame = tuple(t / 10 for t in _timings(one_frame, args.repeats))
    args_ekf = (plans, scene.sensor, scene.motion_noise)
    precompute = _timings(lambda: TrajectoryLikelihood(*args_ekf, frames=scene.frames), args.repeats)
    with ige.handlers.cache():
        G.plan_all_goals(scene)
        online = _timings(lambda: G.online_posterior(scene, y, plans), args.repeats)
        pairs = [(_timings(lambda: G.enumerated_posterior(scene, y), 1),
                  _timings(lambda: G.online_posterior(scene, y, plans), 1)) for _ in range(args.repeats)]
    enum = tuple(np.concatenate([e[i] for e, _ in pairs]) for i in (0, 1))
    enum_base = np.concatenate([o[0] for _, o in pairs])
    runs = max(3, args.repeats // 2)
    coord = _timings(lambda: cr.coordinate(seed=0), runs)

    timing = ["--timing", args.cli_timing] if args.cli_timing != "free" else []

    def cli(*a):
        out = [(_child(["ppl-ige", *a, "--json"]), _child(BARE)) for _ in range(runs)]
        return tuple(np.array([c[i] for c, _ in out]) for i in (0, 1)), np.array([b[0] for _, b in out])
    park_cli, park_bare = cli("park", "--spot", "4", *timing)
    coord_cli, coord_bare = cli("coordinate-reach")

    b = scene.body
    print(load0)
    print(f"parking lot: {scene.n_spots} spots, {scene.frames} frames, car nx={b.nx} nu={b.nu}")
    print(f"plan all spots, cold (first call):       {cold:8.3f} s  (iterations {plans.iterations.tolist()})")
    print(f"plan all spots, again (median):          {np.median(warm[0]):8.3f} s")
    print(f"one frame's posterior update ({scene.n_spots} spots):  {1e3 * np.median(per_frame[0]):8.3f} ms")
    print(f"EKF precomputation ({scene.n_spots} plans):        {1e3 * np.median(precompute[0]):8.3f} ms")
    print(f"online inference, whole drive (EKF cached): {1e3 * np.median(online[0]):5.3f} ms")
    print(f"enumerate, whole drive (plans and EKF cached): {np.median(enum[0]):6.3f} s")
    print(f"coordinate(seed=0), in process:          {np.median(coord[0]):8.3f} s")
    print(f"ppl-ige park --spot 4 --json{' '.join([''] + timing)} (wall): {np.median(park_cli[0]):8.3f} s")
    print(f"ppl-ige coordinate-reach --json (wall):  {np.median(coord_cli[0]):8.3f} s")
    print("\nmedian (min-max) over the calls, wall | CPU:")
    for label, (w, c), scale, unit in (
            ("plan all spots, again", warm, 1, "s"), ("one frame's posterior update", per_frame, 1e3, "ms"),
            ("EKF precomputation", precompute, 1e3, "ms"),
            ("online inference, whole drive", online, 1e3, "ms"),
            ("enumerate, whole drive", enum, 1e3, "ms"), ("coordinate(seed=0), in process", coord, 1, "s"),
            ("ppl-ige park --spot 4 --json", park_cli, 1, "s"),
            ("ppl-ige coordinate-reach --json", coord_cli, 1, "s")):
        print(f"  {label:<34} {_spread(w, scale)} | {_spread(c, scale)} {unit}  ({len(w)} calls)")
    print("baselines of the same run, paired:")
    print(f"  online inference after each enumeration: {_spread(enum_base, 1e3)} ms; enumerate / online "
          f"{_spread(enum[0] / enum_base, 1, 1)}")
    for label, (w, _), bare in (("park", park_cli, park_bare), ("coordinate-reach", coord_cli, coord_bare)):
        print(f"  {label}: a fresh process importing torch, pyro, mujoco after each run {_spread(bare)} s; "
              f"the command - bare imports {_spread(w - bare)} s")
    print(f"load average at the end {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
