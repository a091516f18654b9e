"""Speed and accuracy of goal inference from reaching (issue 2's figures).

    python benchmarks/bench_reaching.py [--repeats 20] [--no-experiment] [--no-cli]

Prints: the 16 plans from cold; the EKF's per-plan precomputation, its content key and a memo
hit (``store=``); one new frame's posterior update over 16 targets; a whole 120-frame online
inference after planning (fast path and enumeration of the Pyro model); the whole
``ppl-ige reach --json`` wall time and peak memory (fresh processes); the 80-trial experiment
(settling frame; the two-way ANOVA on the 16 per-target means, F(3, 11) and F(1, 11), the mixed
model with the target as grouping factor, and the pseudo-replicated trial-level ANOVA for
comparison; the recovery of the true target, a check of the inference on the observer's own plans).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

import numpy as np
import torch

import ppl_ige as ige
import ppl_ige.distributions.trajectory as trajectory
from ppl_ige import goals as G
from ppl_ige.distributions import precomputation_key
from ppl_ige.models import reaching as R
from ppl_ige.models.reaching.experiment import mixed_row_side
from ppl_ige.threads import torch_threads


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def bench_inference(scene, repeats):
    _ = scene.body, scene.sensor
    torch.broadcast_shapes((1,), (1,))
    with ige.handlers.cache() as cache:
        t0 = time.perf_counter()
        plans = G.plan_all_goals(scene)
        t_plan = time.perf_counter() - t0
        print(f"plan 16 targets from cold (in process): {t_plan * 1e3:.0f} ms; "
              f"max final hand error {plans.final_error.max() * 1e3:.2f} mm; "
              f"iterations {plans.iterations.tolist()}")
        y = G.synthetic_observations(scene, 13, seed=0, plans=plans)
    # Outside the cache up to the enumeration, so the EKF precomputation is not memoized.
    args = (plans, scene.sensor, scene.motion_noise)

    def precompute():                                   # no store: computed every time
        trajectory.TrajectoryLikelihood(*args, frames=scene.frames)

    med, best = median_time(precompute, max(3, repeats // 4))
    print(f"EKF precomputation for 16 plans (nominal h, H, covariances, gains; once per plan set): "
          f"median {med * 1e3:.1f} ms, best {best * 1e3:.1f} ms")
    arrays = [torch.as_tensor(getattr(plans, k)) for k in ("states", "A", "B", "gains")]
    med_key, best_key = median_time(lambda: precomputation_key(*arrays, *args[1:], scene.frames), repeats)
    memo: dict = {}
    trajectory.TrajectoryLikelihood(*args, frames=scene.frames, store=memo)
    med_hit, best_hit = median_time(
        lambda: trajectory.TrajectoryLikelihood(*args, frames=scene.frames, store=memo), repeats)
    print(f"its content key (fingerprint of the plans' states, A, B, gains, sensor, noise, frames): "
          f"median {med_key * 1e3:.2f} ms, best {best_key * 1e3:.2f} ms ({100 * med_key / med:.0f}% of "
          f"the precomputation); a memo hit (store=): median {med_hit * 1e3:.2f} ms")
    track = trajectory.TrajectoryLikelihood(*args, frames=scene.frames)
    log_prior = torch.log(scene.goal_probs)

    per_frame = []
    for _ in range(repeats):
        filt = track.filter()
        for row in y:
            t0 = time.perf_counter()
            filt.update(row)
            torch.softmax(log_prior + filt.log_likelihood, 0)
            per_frame.append(time.perf_counter() - t0)
    print(f"one new frame's posterior update over 16 targets (TrajectoryFilter.update + softmax): "
          f"median {np.median(per_frame) * 1e6:.0f} us, "
          f"95th percentile {np.percentile(per_frame, 95) * 1e6:.0f} us")

    def online():
        ll = track.log_likelihoods(y)
        return torch.softmax(log_prior[:, None] + ll.cumsum(-1), 0).T

    med, best = median_time(online, repeats)
    print(f"whole {scene.frames}-frame online inference after planning (fast path, EKF precomputed): "
          f"median {med * 1e3:.1f} ms, best {best * 1e3:.1f} ms")
    med, best = median_time(lambda: G.online_posterior(scene, y, plans), max(3, repeats // 4))
    print(f"whole {scene.frames}-frame online inference after planning, EKF precomputation included "
          f"(ppl_ige.goals.online_posterior): median {med * 1e3:.1f} ms, best {best * 1e3:.1f} ms")
    with ige.handlers.cache(store=cache.store) as cache:       # plans and EKF precomputation memoized
        med, best = median_time(lambda: G.enumerated_posterior(scene, y), max(3, repeats // 2))
        print(f"whole {scene.frames}-frame inference by ppl_ige.inference.enumerate_posterior of the Pyro "
              f"model ({scene.frames} sites, plans from the cache): median {med * 1e3:.1f} ms, "
              f"best {best * 1e3:.1f} ms")
        print(f"(cache: {cache.hits} hits, {cache.misses} misses)")


def bench_cli(runs):
    walls, rss, plans, infers = [], [], [], []
    for i in range(runs):
        cmd = ["/usr/bin/time", "-v", "ppl-ige", "reach", "--target", "3,1", "--seed", str(i), "--json"]
        if not os.path.exists("/usr/bin/time"):
            cmd = cmd[2:]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        walls.append(time.perf_counter() - t0)
        if p.returncode != 0:
            print(p.stderr[-500:])
            raise SystemExit("ppl-ige reach failed")
        out = json.loads(p.stdout)
        plans.append(out["timing_s"]["plan"])
        infers.append(out["timing_s"]["infer"])
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
        if m:
            rss.append(int(m.group(1)) / 1024)
    print(f"`ppl-ige reach --target 3,1 --json` wall time (fresh process, start-up included), {runs} runs: "
          f"median {statistics.median(walls):.2f} s, best {min(walls):.2f} s; its timing_s: plan median "
          f"{statistics.median(plans):.3f} s, infer median {statistics.median(infers):.3f} s")
    if rss:
        print(f"peak memory (max RSS, /usr/bin/time -v): median {statistics.median(rss):.0f} MiB")


def bench_experiment(scene):
    t0 = time.perf_counter()
    trials, _ = R.run_experiment(scene, reaches_per_target=5, seed=0, method="enumerate", progress=False)
    elapsed = time.perf_counter() - t0
    table = R.anova_row_side(trials)
    print(f"experiment: 80 trials (5 noisy reaches x 16 targets), enumeration per trial, {elapsed:.1f} s")
    print(f"final-frame recovery of the true target (a recovery: the reaches are the observer's own "
          f"plans, a check of the inference, not evidence for the model): {trials.final_correct.sum()}/80 "
          f"({100 * trials.final_correct.mean():.1f}%); mean final P(true) {trials.final_p_true.mean():.3f}")
    print("mean settling frame by row:", trials.groupby("row").settling_frame.mean().round(1).to_dict())
    print("mean settling frame by side:", trials.groupby("side").settling_frame.mean().round(1).to_dict())
    print("settling frame by target (row x col):")
    print(trials.pivot_table(index="row", columns="col", values="settling_frame", aggfunc="mean").round(1))
    print("two-way ANOVA on the 16 per-target means (the unit: row and side are properties of the target):")
    print(table)
    print("mixed model, target as grouping factor (MixedLM, REML; Wald chi-square):")
    print(mixed_row_side(trials))
    print("for comparison only, every reach as a unit (pseudo-replicated, the report's analysis):")
    print(R.anova_row_side(trials, unit="trial"))
    print(f"report: row F(3,79)={R.REPORT_ANOVA['row']['F']}, p {R.REPORT_ANOVA['row']['p']}; "
          f"side F(1,79)={R.REPORT_ANOVA['side']['F']}, p {R.REPORT_ANOVA['side']['p']}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--cli-runs", type=int, default=3)
    ap.add_argument("--no-experiment", action="store_true")
    ap.add_argument("--no-cli", action="store_true")
    ap.add_argument("--torch-threads", type=int, default=1, help="torch threads for the in-process figures")
    args = ap.parse_args()
    print(f"torch {torch.__version__}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}, "
          f"torch threads {args.torch_threads} (ppl_ige.threads.torch_threads)")
    scene = R.ReachingScene.default()
    with torch_threads(args.torch_threads):
        bench_inference(scene, args.repeats)
    if not args.no_cli:
        bench_cli(args.cli_runs)
    if not args.no_experiment:
        bench_experiment(scene)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
