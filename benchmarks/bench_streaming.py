"""Online at sensor speed: the timed goal posterior one frame at a time.

1. Per-frame update time of :class:`ppl_ige.goals.timing.OnlineTimedPosterior` on the reaching
   scene (16 targets x 6 durations x 31 onsets = 2976 hypotheses): median and 99th percentile,
   every frame seen, and with lost frames (own covariances from the first lost frame on); beside
   it, in the same run, the baseline of the scene's earlier grid (onsets every 10 frames: 672).
2. Start-to-ready time of ``ppl-ige reach --stream`` (process start to its "ready" line).
3. A recorded reach replayed at 30 Hz through the pipe (a writer thread writes one row every
   33.3 ms): per frame the lag from the row's write to its JSON line, and whether any frame
   fell behind (a lag over one frame period, or lags that grow). ``--repeats`` replays, each in a
   fresh process, each followed by the baseline of the same repeat: the same rows through
   ``reach --stream --timing fixed`` (the fixed-timing lesion, 16 hypotheses); the lag's median,
   p99 and max are given as median (min-max) over the replays. Part 4 replays likewise.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_streaming.py [--repeats 3] [--hz 30]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

PIPE = subprocess.PIPE
STREAM = [sys.executable, "-m", "ppl_ige.models.cli", "reach", "--stream"]

def reach_recording(scene, timed, frames: int = 150):
    from ppl_ige.goals.timing import timed_observations

    return timed_observations(scene, timed, 9, 3, 30, frames, seed=2)


def update_times(scene, timed, y, repeats: int, fixed: bool = False):
    from ppl_ige.goals.timing import OnlineTimedPosterior

    times = []
    for _ in range(repeats):
        online = OnlineTimedPosterior(scene, timed, fixed=fixed, frames=len(y))
        for row in y:
            t0 = time.perf_counter()
            online.update(row)
            times.append(time.perf_counter() - t0)
    return np.array(times)


def summary(times):
    return f"median {1e3 * np.median(times):.3f} ms, p99 {1e3 * np.percentile(times, 99):.3f} ms, " \
           f"max {1e3 * times.max():.3f} ms ({len(times)} updates)"


CONTINUOUS = ["--goals", "continuous", "--method", "smc"]
"""The options of ``reach --stream`` with a target anywhere on the table (2,000 particles)."""


def start_to_ready(extra=()):
    """Seconds from starting ``reach --stream`` to its ready line, and the line."""
    t0 = time.perf_counter()
    p = subprocess.Popen(STREAM + list(extra), stdin=PIPE, stdout=PIPE, stderr=PIPE, text=True)
    line = p.stderr.readline()
    ready = time.perf_counter() - t0
    p.communicate(timeout=60)  # closes stdin: an empty stream
    return ready, line.strip()


def replay(y, hz: float, extra=()):
    """Replay ``y`` through ``reach --stream`` (with options ``extra``) at ``hz``: per frame the
    lag (s) from writing its row to reading its JSON line, and the seconds the command reported."""
    p = subprocess.Popen(STREAM + list(extra), stdin=PIPE, stdout=PIPE, stderr=PIPE, text=True, bufsize=1)
    ready = p.stderr.readline()
    assert ready.startswith("ready"), ready
    written = [None] * len(y)
    period = 1.0 / hz

    def writer():
        p.stdin.write("x,y,z\n")
        p.stdin.flush()
        start = time.perf_counter()
        for t, row in enumerate(y):
            wait = start + t * period - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            written[t] = time.perf_counter()
            p.stdin.write(",".join(f"{v:.6f}" for v in row) + "\n")
            p.stdin.flush()
        p.stdin.close()

    w = threading.Thread(target=writer)
    w.start()
    lags, seconds = [], []
    for t in range(len(y)):
        line = p.stdout.readline()
        got = time.perf_counter()
        out = json.loads(line)
        assert out["frame"] == t
        lags.append(got - written[t])
        seconds.append(out["seconds"])
    w.join()
    p.stdout.read()
    p.stderr.read()
    p.wait(timeout=60)
    return np.array(lags), np.array(seconds), ready.strip()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="passes over the recording for the update times")
    ap.add_argument("--hz", type=float, default=30.0, help="replay rate of the recorded reach")
    ap.add_argument("--frames", type=int, default=150, help="frames of the recorded reach")
    args = ap.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}; {args.repeats} repeats")

    import ppl_ige as ige
    from ppl_ige.goals.timing import plan_timed
    from ppl_ige.models.reaching.scene import ReachingScene
    from ppl_ige.threads import torch_threads

    with torch_threads(1):
        scene = ReachingScene.default()
        t0 = time.perf_counter()
        with ige.handlers.cache():
            timed = plan_timed(scene, scene.timing_grid())
        t_plan = time.perf_counter() - t0
        print(f"plan 16 targets x {timed.grid.n_durations} durations (in-process): {t_plan:.2f} s")
        y = reach_recording(scene, timed, args.frames)
        lost = y.copy()
        lost[[12, 13, 70]] = np.nan
        with ige.handlers.cache():
            coarse = plan_timed(scene, scene.timing_grid(onset_step=10))
        for label, plans in (("", timed), ("baseline, onsets every 10 frames: ", coarse)):
            update_times(scene, plans, y[:5], 1)  # warm up (tables built)
            n_hyp = plans.n_goals * plans.grid.n_durations * plans.grid.n_onsets
            print(f"1. {label}per-frame update, {n_hyp} hypotheses")
            print("   all seen:              " + summary(update_times(scene, plans, y, args.repeats)))
            print("   3 lost frames:         " + summary(update_times(scene, plans, lost, args.repeats)))
            lesion = update_times(scene, plans, y, args.repeats, fixed=True)
            print("   fixed timing (lesion): " + summary(lesion))

    ready = [start_to_ready() for _ in range(args.repeats)]
    r = np.array([s for s, _ in ready])
    print(f"2. start to ready of reach --stream: median {np.median(r):.2f} s (min {r.min():.2f}, "
          f"max {r.max():.2f}; {len(r)} runs); {ready[-1][1]!r}")

    replays(y, args.hz, args.repeats, (), "3.")

    from ppl_ige.goals.atlas_filter import AtlasTables, ContinuousGoalSMC
    from ppl_ige.models.reaching.continuous import PlanBank, scene_atlas, synthetic_reach_to

    with torch_threads(1):
        atlas = scene_atlas(scene)                      # built and cached before the command starts
        tables = AtlasTables(atlas, scene.sensor, scene.motion_noise, scene.frames)
        yc = synthetic_reach_to(scene, np.array([0.3, -0.05]), seed=1, bank=PlanBank(scene.body))
        times = []
        for r in range(args.repeats):
            smc = ContinuousGoalSMC(tables, particles=2000, seed=r)
            times += [o["seconds"] for o in smc.run(yc)]
    print("4. a target anywhere on the table, ContinuousGoalSMC with 2,000 particles: per-frame update "
          + summary(np.array(times)))
    ready = [start_to_ready(CONTINUOUS) for _ in range(args.repeats)]
    r = np.array([s for s, _ in ready])
    print(f"   start to ready of reach --stream --goals continuous (atlas cached): median {np.median(r):.2f} "
          f"s; {ready[-1][1]!r}")
    replays(yc, args.hz, args.repeats, CONTINUOUS, "  ")
    print(f"load average at the end {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


FIXED = ["--timing", "fixed"]
"""The replays' baseline: the fixed-timing lesion of ``reach --stream`` (16 hypotheses)."""


def replays(y, hz, repeats, extra, label):
    """``repeats`` replays of ``y`` with options ``extra``, each followed by the fixed-timing
    baseline; the first replay printed whole, then every repeat's lags as median (min-max)."""
    runs, base = [], []
    for _ in range(repeats):
        runs.append(replay(y, hz, extra)[:2])
        base.append(replay(y, hz, FIXED)[:2])
    report_replay(*runs[0], len(y), hz, label)              # the first replay, whole
    period = 1.0 / hz
    for name, rs in (("", runs), ("baseline, --timing fixed: ", base)):
        def over(f, rs=rs):
            v = 1e3 * np.array([f(lags) for lags, _ in rs])
            return f"{np.median(v):.2f} ({v.min():.2f}-{v.max():.2f})"
        seconds = 1e3 * np.array([np.median(sec) for _, sec in rs])
        print(f"   {name}{len(rs)} replays, median (min-max) over them: lag median {over(np.median)} ms, "
              f"p99 {over(lambda v: np.percentile(v, 99))} ms, max {over(np.max)} ms; command's own "
              f"seconds median {np.median(seconds):.2f} ({seconds.min():.2f}-{seconds.max():.2f}) ms; "
              f"frames behind {[int((lags > period).sum()) for lags, _ in rs]} of {len(y)}")
    ratio = np.array([np.median(a) / np.median(b) for (a, _), (b, _) in zip(runs, base)])
    print(f"   lag median / the baseline's, paired by repeat: {np.median(ratio):.2f} "
          f"({ratio.min():.2f}-{ratio.max():.2f})")


def report_replay(lags, seconds, n, hz, label):
    """Print a replay's lags and whether any frame fell behind."""
    period = 1.0 / hz
    behind = int((lags > period).sum())
    half = len(lags) // 2
    print(f"{label} replay of a {n}-frame reach at {hz:g} Hz through the pipe: lag write -> JSON line "
          f"median {1e3 * np.median(lags):.2f} ms, p99 {1e3 * np.percentile(lags, 99):.2f} ms, "
          f"max {1e3 * lags.max():.2f} ms (frame {int(lags.argmax())}); "
          f"command's own seconds median {1e3 * np.median(seconds):.2f} ms, max {1e3 * seconds.max():.2f} ms")
    print(f"   frames behind (lag > one period of {1e3 * period:.1f} ms): {behind} of {len(lags)}; "
          f"median lag first half {1e3 * np.median(lags[:half]):.2f} ms, second half "
          f"{1e3 * np.median(lags[half:]):.2f} ms ({'falls behind' if behind else 'keeps up'})")


if __name__ == "__main__":
    main()
