"""The report's experiment with reach durations that grow with distance (Fitts' law).

    python benchmarks/bench_reaching_fitts.py [--method enumerate|online] [--reaches 5]
                                              [--setting A,B,WIDTH ...] [--no-baseline]

For the built-in scene with ``movement_time`` off (the baseline) and on (each Fitts setting
``MT = a + b log2(2 D / width)``, D from the hand's start to the target), prints: the arrival
frame of each target (4x4, row 0 nearest, column 0 on the left hand's side), the planned hand's
distance to its nearest neighbour's planned hand at a few frames (mean per row), the 80-trial
experiment's recovery and mean settling frame by row and side, and the settling frame on row
and side with the target as the unit (row and side are properties of the target; its reaches are
repeated measurements): the two-way ANOVA of the 16 per-target means (residual df 11) and the
mixed model with the target as grouping factor, then, for comparison only, the trial-level ANOVA
(``models/reaching/experiment.py``'s ``run_experiment``, ``anova_row_side``, ``mixed_row_side``).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

import ppl_ige as ige
from ppl_ige import goals as G
from ppl_ige.models import reaching as R
from ppl_ige.models.reaching.experiment import mixed_row_side

SETTINGS = [(0.1, 0.15, 0.02), (0.0, 0.2, 0.03), (0.3, 0.1, 0.02)]
"""(a s, b s/bit, width m): arrivals between about 0.6 and 1.0 s for the 0.15-0.48 m reaches."""


def separation_by_row(scene, plans, frames=(30, 45, 60)):
    """Mean over each row of the planned hand's distance (cm) to the nearest other target's planned hand."""
    H = scene.sensor.observe(plans.states).numpy()[:, : scene.frames, :3]
    D = np.linalg.norm(H[:, None] - H[None], axis=-1)
    D[np.arange(16), np.arange(16)] = np.inf
    return {f: (100 * D.min(1)[:, f]).reshape(4, 4).mean(1).round(2).tolist() for f in frames}


def run(scene, label, reaches, method):
    print(f"\n=== {label} ===")
    if scene.movement_time is not None:
        print("movement times (s):\n", scene.movement_times().reshape(4, 4).round(3))
        print("arrival frames:\n", scene.arrival_frames().reshape(4, 4))
    t0 = time.perf_counter()
    with ige.handlers.cache():
        plans = G.plan_all_goals(scene)
    hand = scene.body.site_positions(plans.states, "hand")[..., 0, :]
    err = np.linalg.norm(hand - scene.targets[:, None], axis=-1)
    arrive = scene.arrival_frames()
    arrive = np.full(16, scene.horizon) if arrive is None else arrive
    held = max(err[g, arrive[g]:].max() for g in range(16))
    print(f"plans: {time.perf_counter() - t0:.2f} s, converged {bool(plans.converged.all())}, "
          f"max hand error from the arrival frame on {held * 1e3:.2f} mm")
    print("nearest-neighbour separation of planned hands (cm), mean by row, at frames:",
          separation_by_row(scene, plans))
    t0 = time.perf_counter()
    trials, _ = R.run_experiment(scene, reaches_per_target=reaches, seed=0, method=method, progress=False)
    print(f"experiment ({len(trials)} trials, {method}): {time.perf_counter() - t0:.1f} s; "
          f"final MAP correct {int(trials.final_correct.sum())}/{len(trials)}")
    print("mean settling frame by row:", trials.groupby("row").settling_frame.mean().round(1).tolist())
    print("mean settling frame by side:", trials.groupby("side").settling_frame.mean().round(1).to_dict())
    print("mean settling frame by target (4x4):\n",
          trials.groupby("target").settling_frame.mean().to_numpy().reshape(4, 4).round(1))
    print("two-way ANOVA on the 16 per-target means (the target is the unit; residual df 11):")
    print(R.anova_row_side(trials).round(4).to_string())
    print("mixed model, target as grouping factor (statsmodels MixedLM, REML, Wald chi2):")
    print(mixed_row_side(trials).round(4).to_string())
    print(f"for comparison only, every reach as a unit (pseudo-replicated; residual df {len(trials) - 5}):")
    print(R.anova_row_side(trials, unit="trial").round(4).to_string())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="enumerate", choices=("enumerate", "online"))
    ap.add_argument("--reaches", type=int, default=5, help="noisy reaches per target")
    ap.add_argument("--setting", action="append", default=None, metavar="A,B,WIDTH",
                    help="a Fitts setting (repeatable); default: the three in SETTINGS")
    ap.add_argument("--no-baseline", action="store_true", help="skip the scene without movement_time")
    args = ap.parse_args()
    settings = SETTINGS if args.setting is None else [tuple(map(float, s.split(","))) for s in args.setting]
    base = R.ReachingScene.default()
    if not args.no_baseline:
        run(base, "baseline: movement_time null (every reach lasts all frames)", args.reaches, args.method)
    for a, b, w in settings:
        scene = dataclasses.replace(base, movement_time={"a": a, "b": b, "width": w})
        run(scene, f"Fitts: a = {a} s, b = {b} s/bit, width = {w} m", args.reaches, args.method)


if __name__ == "__main__":
    main()
