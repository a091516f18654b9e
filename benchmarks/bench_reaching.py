"""Speed and accuracy of goal inference from reaching (issue 2's figures).

    python benchmarks/bench_reaching.py [--repeats 20] [--no-experiment] [--no-cli]

Prints: the 16 plans from cold; the EKF's per-plan precomputation, its content key and a memo
hit (``store=``); one new frame's posterior update over 16 targets; a whole 120-frame online
inference after planning (fast path and enumeration of the Pyro model); the whole
``ppl-ige reach --json`` wall time and peak memory (fresh processes); the 80-trial experiment
(settling frame; the two-way ANOVA on the 16 per-target means, F(3, 11) and F(1, 11), the mixed
model with the target as grouping factor, and the pseudo-replicated trial-level ANOVA for
comparison; the recovery of the true target, a check of the inference on the observer's own plans).

Timings are over ``--repeats`` calls (``--cli-runs`` runs of the command), printed as median and best
and, beside them, median (min-max) of wall and process CPU. Baselines of the same run: the fast
path (EKF precomputed) timed after each enumeration, paired; a fresh process importing torch,
Pyro and MuJoCo after each run of the command (its CPU: the child's user + system time).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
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
    """Median and min of ``fn``'s wall seconds over ``repeats`` calls (:func:`timings` keeps all)."""
    walls, _ = timings(fn, repeats)
    return statistics.median(walls), min(walls)


def timings(fn, repeats):
    """Wall and process CPU seconds of ``repeats`` calls of ``fn``: two lists."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return walls, cpus


def spread(values, scale=1.0, digits=1) -> str:
    """``median (min-max)`` of ``values`` times ``scale``."""
    v = np.asarray(values, dtype=float) * scale
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


def report(label, walls, cpus, unit="ms", digits=1):
    """One line: ``label``, wall and CPU as median (min-max) over the calls."""
    scale = {"ms": 1e3, "s": 1.0}[unit]
    print(f"{label}, {len(walls)} calls: wall median (min-max) {spread(walls, scale, digits)} {unit}, "
          f"CPU {spread(cpus, scale, digits)} {unit}")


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

    walls, cpus = timings(precompute, max(3, repeats // 4))
    med = statistics.median(walls)
    report("EKF precomputation for 16 plans (nominal h, H, covariances, gains; once per plan set)",
           walls, cpus)
    arrays = [torch.as_tensor(getattr(plans, k)) for k in ("states", "A", "B", "gains")]
    keys = timings(lambda: precomputation_key(*arrays, *args[1:], scene.frames), repeats)
    med_key, best_key = statistics.median(keys[0]), min(keys[0])
    memo: dict = {}
    trajectory.TrajectoryLikelihood(*args, frames=scene.frames, store=memo)
    med_hit, best_hit = median_time(
        lambda: trajectory.TrajectoryLikelihood(*args, frames=scene.frames, store=memo), repeats)
    print(f"its content key (fingerprint of the plans' states, A, B, gains, sensor, noise, frames): "
          f"median {med_key * 1e3:.2f} ms, best {best_key * 1e3:.2f} ms ({100 * med_key / med:.0f}% of "
          f"the precomputation); a memo hit (store=): median {med_hit * 1e3:.2f} ms")
    report("   its content key", *keys, digits=2)
    track = trajectory.TrajectoryLikelihood(*args, frames=scene.frames)
    log_prior = torch.log(scene.goal_probs)

    per_frame, passes = [], []
    for _ in range(repeats):
        filt = track.filter()
        one = []
        for row in y:
            t0 = time.perf_counter()
            filt.update(row)
            torch.softmax(log_prior + filt.log_likelihood, 0)
            one.append(time.perf_counter() - t0)
        per_frame += one
        passes.append(one)
    print(f"one new frame's posterior update over 16 targets (TrajectoryFilter.update + softmax): "
          f"median {np.median(per_frame) * 1e6:.0f} us, "
          f"95th percentile {np.percentile(per_frame, 95) * 1e6:.0f} us")
    print(f"   per pass over the {len(y)} frames ({repeats} passes), median (min-max) over the passes: "
          f"median {spread([np.median(p) for p in passes], 1e6, 0)} us, "
          f"95th percentile {spread([np.percentile(p, 95) for p in passes], 1e6, 0)} us")

    def online():
        ll = track.log_likelihoods(y)
        return torch.softmax(log_prior[:, None] + ll.cumsum(-1), 0).T

    walls, cpus = timings(online, repeats)
    print(f"whole {scene.frames}-frame online inference after planning (fast path, EKF precomputed): "
          f"median {statistics.median(walls) * 1e3:.1f} ms, best {min(walls) * 1e3:.1f} ms")
    report("   the same", walls, cpus, digits=2)
    walls, cpus = timings(lambda: G.online_posterior(scene, y, plans), max(3, repeats // 4))
    print(f"whole {scene.frames}-frame online inference after planning, EKF precomputation included "
          f"(ppl_ige.goals.online_posterior): median {statistics.median(walls) * 1e3:.1f} ms, "
          f"best {min(walls) * 1e3:.1f} ms")
    report("   the same", walls, cpus)
    with ige.handlers.cache(store=cache.store) as cache:       # plans and EKF precomputation memoized
        enum, fast = [], []                                    # the fast path: the baseline, same repeat
        for _ in range(max(3, repeats // 2)):
            enum.append(timings(lambda: G.enumerated_posterior(scene, y), 1))
            fast.append(timings(online, 1))
        walls, cpus = ([e[i][0] for e in enum] for i in (0, 1))
        base = [f[0][0] for f in fast]
        print(f"whole {scene.frames}-frame inference by ppl_ige.inference.enumerate_posterior of the Pyro "
              f"model ({scene.frames} sites, plans from the cache): "
              f"median {statistics.median(walls) * 1e3:.1f} ms, best {min(walls) * 1e3:.1f} ms")
        report("   the same", walls, cpus)
        print(f"   baseline of the same repeat, the fast path: wall {spread(base, 1e3, 2)} ms; "
              f"enumeration / fast path, paired: {spread([e / b for e, b in zip(walls, base)], 1, 1)}")
        print(f"(cache: {cache.hits} hits, {cache.misses} misses)")


BARE = [sys.executable, "-c", "import torch, pyro, mujoco"]
"""The baseline of every run of the command: a fresh process that imports torch, Pyro and MuJoCo."""


def child_run(cmd):
    """``subprocess.run(cmd)``, its wall seconds and its CPU seconds (user + system, the child's)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return p, wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def bench_cli(runs, timing="free"):
    walls, cpus, rss, plans, infers, bare = [], [], [], [], [], []
    for i in range(runs):
        cmd = ["/usr/bin/time", "-v", "ppl-ige", "reach", "--target", "3,1", "--seed", str(i), "--json"]
        cmd += ["--timing", timing] if timing != "free" else []
        if not os.path.exists("/usr/bin/time"):
            cmd = cmd[2:]
        p, wall, cpu = child_run(cmd)
        walls.append(wall)
        cpus.append(cpu)
        bare.append(child_run(BARE)[1:])
        if p.returncode != 0:
            print(p.stderr[-500:])
            raise SystemExit("ppl-ige reach failed")
        out = json.loads(p.stdout)
        plans.append(out["timing_s"]["plan"])
        infers.append(out["timing_s"]["infer"])
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
        if m:
            rss.append(int(m.group(1)) / 1024)
    extra = f" --timing {timing}" if timing != "free" else ""
    print(f"`ppl-ige reach --target 3,1 --json{extra}` wall time (fresh process, start-up included), "
          f"{runs} runs: "
          f"median {statistics.median(walls):.2f} s, best {min(walls):.2f} s; its timing_s: plan median "
          f"{statistics.median(plans):.3f} s, infer median {statistics.median(infers):.3f} s")
    print(f"   over the {runs} runs, median (min-max): wall {spread(walls, 1, 2)} s, "
          f"CPU {spread(cpus, 1, 2)} s; "
          f"baseline of the same run, a fresh process importing torch, pyro and mujoco: wall "
          f"{spread([b[0] for b in bare], 1, 2)} s, CPU {spread([b[1] for b in bare], 1, 2)} s; "
          f"command - bare imports, paired: wall {spread([w - b[0] for w, b in zip(walls, bare)], 1, 2)} s")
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
    ap.add_argument("--cli-timing", default="free", choices=("free", "fixed"),
                    help="the command's --timing (default free, the command's: 16 targets x 6 durations)")
    ap.add_argument("--torch-threads", type=int, default=1, help="torch threads for the in-process figures")
    args = ap.parse_args()
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
          f"torch {torch.__version__}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}, "
          f"torch threads {args.torch_threads} (ppl_ige.threads.torch_threads)")
    scene = R.ReachingScene.default()
    with torch_threads(args.torch_threads):
        bench_inference(scene, args.repeats)
    if not args.no_cli:
        bench_cli(args.cli_runs, args.cli_timing)
    if not args.no_experiment:
        bench_experiment(scene)
    print(f"load average at the end {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
