"""Fast reaches on the built-in arm: is the goal read before the hand arrives, and what limits it?

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_onset_resolution.py [--markdown FILE] [--repeats 3]

The timed model (goal, duration and onset enumerated on a grid, ``ReachingScene.timing_grid``) on
minimum-jerk reaches (Flash & Hogan 1985; made by neither model), 8 mm noise, a 0.5 s hold. A
reach *settles before arrival* when the true target is the MAP at every frame from some frame
before the hand arrives on. Grids compared: the durations (6, the default, or 9) and the onset
step (10, 5 or 2 frames of 10 ms).

Sets, fixed before each comparison was looked at:

* ``earlier`` (the previous session's check, where the 9-duration grid was proposed): targets
  0, 2, 5, 7, 8, 10, 13, 15, 0.4 s reaches, onsets 0 and 0.1 s, seed = target.
* ``tuning``: targets 1, 3, 4, 6, 9, 11, 12, 14, durations 0.35, 0.4, 0.45, 0.7, 1.0, 1.5 s, onsets
  0 and 0.05 s, seed 100 + target. The 9-duration grid was re-checked here (and failed: no
  better than 6); the onset steps were compared here and the 2-frame step chosen.
* ``evaluation``: all 16 targets, durations 0.3, 0.35, 0.4, 0.6, 1.2 s, onsets 0.02, 0.05 and
  0.08 s (off the 10-frame grid), seed 200 + target. Only the final comparison was run on it.

Cost: CPU seconds of one Pyro enumeration of the timed program (``enumerate_posterior``) and of
the fast path (``timed_posterior``) on a 141-frame reach, medians of ``--repeats``, with the
planning time; all grids in the same run.
"""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import time

import numpy as np
from tqdm import tqdm

import ppl_ige as ige
from ppl_ige.goals import settling_frame
from ppl_ige.goals.timing import plan_timed, timed_goal_model, timed_posterior
from ppl_ige.inference import enumerate_posterior
from ppl_ige.models.reaching.minimum_jerk import minimum_jerk_reach
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.threads import torch_threads

HOLD_S = 0.5
NOISE_M = 0.008
SETS = {
    "earlier": ((0, 2, 5, 7, 8, 10, 13, 15), (0.4,), (0.0, 0.1), 0),
    "tuning": ((1, 3, 4, 6, 9, 11, 12, 14), (0.35, 0.4, 0.45, 0.7, 1.0, 1.5), (0.0, 0.05), 100),
    "evaluation": (tuple(range(16)), (0.3, 0.35, 0.4, 0.6, 1.2), (0.02, 0.05, 0.08), 200),
}
"""name -> (targets, durations s, onsets s, seed offset)."""
GRIDS = {"tuning": ((6, 10), (9, 10), (6, 5), (6, 2)), "earlier": ((6, 10), (9, 10), (6, 2)),
         "evaluation": ((6, 10), (6, 2))}
"""The (durations, onset step) grids run on each set."""


def run_set(scene, timed, name):
    """{(duration, onset): (settled before arrival, median frames early, final right, reaches)}."""
    targets, durations, onsets, seed0 = SETS[name]
    out = {}
    for duration in durations:
        for onset in onsets:
            rows = []
            for g in targets:
                y, arrival = minimum_jerk_reach(scene.hand_start(), scene.targets[g], duration, onset, HOLD_S,
                                                scene.body.dt, NOISE_M, seed=seed0 + g)
                p = timed_posterior(scene, y, timed).goal.numpy()
                settle = settling_frame(p, g)
                rows.append((settle < arrival, arrival - settle, bool(p[-1].argmax() == g)))
            out[duration, onset] = (sum(r[0] for r in rows), float(np.median([r[1] for r in rows])),
                                    sum(r[2] for r in rows), len(rows))
    return out


def cost(scene, timed, repeats):
    """Median CPU seconds of the fast path and of Pyro's enumeration on one 141-frame reach."""
    y, _ = minimum_jerk_reach(scene.hand_start(), scene.targets[5], 0.7, 0.2, HOLD_S, scene.body.dt, NOISE_M,
                              seed=1)
    timed_posterior(scene, y, timed)  # the tables, once
    fast, pyro_ = [], []
    for _ in range(repeats):
        t = time.process_time()
        timed_posterior(scene, y, timed)
        fast.append(time.process_time() - t)
        t = time.process_time()
        enumerate_posterior(timed_goal_model, scene, y, timed, max_plate_nesting=0)
        pyro_.append(time.process_time() - t)
    return (statistics.median(fast), min(fast), max(fast)), (statistics.median(pyro_), min(pyro_), max(pyro_))


def page(results, costs, started, repeats) -> str:
    lines = ["## Onset resolution: fast reaches on the built-in arm", "",
             f"`OPENBLAS_NUM_THREADS=1 python benchmarks/bench_onset_resolution.py --repeats {repeats}`, "
             f"{started} UTC, load average {os.getloadavg()[0]:.1f} at the end. The sets and what was "
             "chosen on which are in the script's docstring. Cells: reaches settled before the hand "
             "arrives / reaches (median frames early; final MAP right).", ""]
    for name, by_grid in results.items():
        targets, durations, onsets, _ = SETS[name]
        grids = list(by_grid)
        lines += [f"**{name}** set ({len(targets)} targets, seed offset {SETS[name][3]}):", "",
                  "| duration s | onset s | "
                  + " | ".join(f"{d} durations, onset step {s}" for d, s in grids) + " |",
                  "|---|---|" + "---|" * len(grids)]
        for duration in durations:
            for onset in onsets:
                cells = []
                for grid in grids:
                    ok, early, right, n = by_grid[grid][duration, onset]
                    cells.append(f"{ok}/{n} ({early:+.0f}; {right}/{n})")
                lines.append(f"| {duration} | {onset} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["Cost on one 141-frame reach (CPU s, median (min-max) of the repeats; plans: once per grid):",
              "",
              "| grid | hypotheses | plan | fast path | Pyro enumeration |", "|---|---|---|---|---|"]
    for (d, s), (plan_s, n_hyp, fast, pyro_) in costs.items():
        lines.append(f"| {d} durations, onset step {s} | {n_hyp} | {plan_s:.2f} | {fast[0]:.3f} "
                     f"({fast[1]:.3f}-{fast[2]:.3f}) | {pyro_[0]:.2f} ({pyro_[1]:.2f}-{pyro_[2]:.2f}) |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", help="also write the tables there")
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the cost figures (default 3)")
    ap.add_argument("--sets", nargs="+", choices=tuple(SETS), default=tuple(SETS))
    args = ap.parse_args(argv)
    started = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")
    scene = ReachingScene.default()
    grids = sorted({g for name in args.sets for g in GRIDS[name]})
    results, costs = {name: {} for name in args.sets}, {}
    with torch_threads(1):
        for n_d, step in tqdm(grids, desc="grids"):
            with ige.handlers.cache():
                t = time.process_time()
                timed = plan_timed(scene, scene.timing_grid(n_durations=n_d, onset_step=step))
                plan_s = time.process_time() - t
                for name in args.sets:
                    if (n_d, step) in GRIDS[name]:
                        results[name][n_d, step] = run_set(scene, timed, name)
                n_hyp = timed.n_goals * timed.grid.n_durations * timed.grid.n_onsets
                costs[n_d, step] = (plan_s, n_hyp, *cost(scene, timed, args.repeats))
    text = page(results, costs, started, args.repeats)
    print(text)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
