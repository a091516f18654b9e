"""SMC latency: the time of one frame's update, not a whole recording's wall time over its frames.

The streaming SMC path is ``reach --stream --goals continuous --method smc``: a target anywhere
on the table, :class:`ppl_ige.goals.atlas_filter.ContinuousGoalSMC` (2,000 particles) over the
scene's plan atlas, one ``update(frame)`` per arriving frame. Measured, each over ``--repeats``
(>= 3) repeats with their own seeds, median and 95th percentile over frames (and each repeat's
own, to give their range):

1. in process: from handing a frame to ``update`` to its posterior summary, per frame;
2. through the command: a 120-frame reach replayed at ``--hz`` through the pipe (a writer
   thread writes one row every period), from a row's write to its JSON line (a fresh process per
   repeat), and the frames that fell behind (a lag over one period);
3. baselines in the same run: the figure this replaces, the same filter's whole-recording wall
   time divided by its frames; the offline discrete SMC (``ppl_ige.inference.smc``, 2,000
   particles, 16 targets) whole-run wall over frames and its recorded per-step times; and the
   enumerated stream (``OnlineTimedPosterior``, the scene's 2976 timing hypotheses) per-frame update.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_smc_latency.py [--repeats 3] [--hz 30]
"""

from __future__ import annotations

import argparse
import datetime
import os
import time

import numpy as np

PARTICLES = 2000
TARGET = (0.30, -0.05)
"""The table point the replayed continuous reach goes to (bench_streaming.py's part 4)."""


def spread(per_repeat: list[np.ndarray]) -> str:
    """Pooled median and p95 over every frame of every repeat (ms), and the range of each repeat's."""
    pooled = np.concatenate(per_repeat)
    med = [np.median(x) for x in per_repeat]
    p95 = [np.percentile(x, 95) for x in per_repeat]
    return (f"median {1e3 * np.median(pooled):.2f} ms (repeats {1e3 * min(med):.2f}-{1e3 * max(med):.2f}), "
            f"p95 {1e3 * np.percentile(pooled, 95):.2f} ms ({1e3 * min(p95):.2f}-{1e3 * max(p95):.2f}), "
            f"max {1e3 * pooled.max():.2f} ms; {len(per_repeat)} repeats x {len(per_repeat[0])} frames")


def in_process(tables, y, repeats: int):
    """Per-frame update latencies (s) of ContinuousGoalSMC, one array per repeat (seed = repeat),
    and each repeat's whole wall time."""
    from ppl_ige.goals.atlas_filter import ContinuousGoalSMC

    lat, wall = [], []
    for r in range(repeats):
        smc = ContinuousGoalSMC(tables, particles=PARTICLES, seed=r)
        times = np.empty(len(y))
        t_run = time.perf_counter()
        for t, row in enumerate(y):
            t0 = time.perf_counter()
            smc.update(row)
            times[t] = time.perf_counter() - t0
        wall.append(time.perf_counter() - t_run)
        lat.append(times)
    return lat, wall


def discrete_offline(scene, repeats: int):
    """The offline discrete SMC on one 120-frame reach: per repeat its wall / frames and its
    per-step times (``step_seconds``)."""
    import ppl_ige as ige
    from ppl_ige.goals import goal_model, plan_all_goals, synthetic_observations
    from ppl_ige.inference.smc import smc

    with ige.handlers.cache():
        plans = plan_all_goals(scene)
        y = synthetic_observations(scene, 5, seed=105, plans=plans)
        smc(goal_model, scene, y[:5], num_particles=200, seed=0, max_plate_nesting=0)   # warm up
        per_frame, steps = [], []
        for r in range(repeats):
            t0 = time.perf_counter()
            post = smc(goal_model, scene, y, num_particles=PARTICLES, rejuvenate=True, seed=r,
                       max_plate_nesting=0)
            per_frame.append((time.perf_counter() - t0) / len(y))
            steps.append(post.diagnostics["step_seconds"].numpy())
    return np.array(per_frame), steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="repeats of every measurement (at least 3)")
    ap.add_argument("--hz", type=float, default=30.0, help="replay rate through the command")
    args = ap.parse_args(argv)
    if args.repeats < 3:
        ap.error("--repeats must be at least 3")
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    from bench_streaming import CONTINUOUS, reach_recording, replay, update_times

    import ppl_ige as ige
    from ppl_ige.goals.atlas_filter import AtlasTables
    from ppl_ige.goals.timing import plan_timed
    from ppl_ige.models.reaching.continuous import PlanBank, scene_atlas, synthetic_reach_to
    from ppl_ige.models.reaching.scene import ReachingScene
    from ppl_ige.threads import torch_threads

    print(f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}, {args.repeats} repeats")
    with torch_threads(1):
        scene = ReachingScene.default()
        atlas = scene_atlas(scene)                      # built and cached before the command starts
        tables = AtlasTables(atlas, scene.sensor, scene.motion_noise, scene.frames)
        tables.rows(np.ones(0, bool))
        y = synthetic_reach_to(scene, np.array(TARGET), seed=1, bank=PlanBank(scene.body))
        in_process(tables, y[:10], 1)                   # warm up
        lat, wall = in_process(tables, y, args.repeats)
        print(f"1. ContinuousGoalSMC ({PARTICLES} particles), one frame's update in process: {spread(lat)}")
        per_frame = np.array(wall) / len(y)
        lo, hi = 1e3 * per_frame.min(), 1e3 * per_frame.max()
        print(f"3a. baseline, the same runs' wall / frames (the figure replaced): median "
              f"{1e3 * np.median(per_frame):.2f} ms (range {lo:.2f}-{hi:.2f})")
        offline, steps = discrete_offline(scene, args.repeats)
        print(f"3b. offline discrete SMC ({PARTICLES} particles, 16 targets, {scene.frames} frames): wall / "
              f"frames median {1e3 * np.median(offline):.2f} ms (range {1e3 * offline.min():.2f}-"
              f"{1e3 * offline.max():.2f}); its recorded per-step times {spread(steps)}")
        with ige.handlers.cache():
            timed = plan_timed(scene, scene.timing_grid())
        yr = reach_recording(scene, timed, 120)
        update_times(scene, timed, yr[:5], 1)           # warm up (tables built)
        enum = [update_times(scene, timed, yr, 1) for _ in range(args.repeats)]
        n_hyp = timed.n_goals * timed.grid.n_durations * timed.grid.n_onsets
        print(f"3c. enumerated stream (OnlineTimedPosterior, {n_hyp} hypotheses), one frame's update: "
              + spread(enum))
    lags, behind = [], []
    for _ in range(args.repeats):
        lag, _seconds, _ready = replay(y, args.hz, CONTINUOUS)
        lags.append(lag)
        behind.append(int((lag > 1.0 / args.hz).sum()))
    print(f"2. reach --stream {' '.join(CONTINUOUS)} at {args.hz:g} Hz, a row's write to its JSON line: "
          f"{spread(lags)}; frames behind (lag > {1e3 / args.hz:.1f} ms) per repeat: {behind}")
    print(f"   load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
