"""Enumeration, importance sampling and SMC on reaching: accuracy against time.

Sections (all on the built-in scene, plans made once and shared, planning time excluded
except where said):

1. discrete targets: each method's distance from enumeration (max over frames of the total
   variation of P(target | frames 0..t)), its log-evidence error in standard errors, and its
   wall time, at several particle counts; SMC's cost per frame;
2. continuous targets (any table point): error of the posterior-mean target against the truth
   at 25/50/75/100% of the reach over synthetic reaches, and the time, planning included;
3. the observation-noise scale inferred jointly with the target;
4. lock-in: a reach whose posterior first leans to a neighbouring target, by SMC with and
   without rejuvenation, against enumeration.

Run:  python benchmarks/bench_inference.py [--small] [--sections 1,2,3,4]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import numpy as np
import torch

import ppl_ige as ige
from ppl_ige.goals import goal_model, online_posterior, plan_all_goals, settling_frame, synthetic_observations
from ppl_ige.inference import enumerate_posterior
from ppl_ige.inference.importance import importance
from ppl_ige.inference.smc import smc
from ppl_ige.models.reaching import ReachingScene, target_row_col
from ppl_ige.models.reaching.continuous import (
    PlanBank,
    reaching_continuous_model,
    reaching_noise_model,
    synthetic_reach_to,
    table_rectangle,
)
from ppl_ige.threads import torch_threads


def tv(p, q):
    p, q = (torch.as_tensor(x, dtype=torch.float64) for x in (p, q))
    return 0.5 * (p - q).abs().sum(-1)


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def discrete(scene, plans, small):
    counts = [200, 2000] if small else [200, 2000, 20_000]
    reaches = [(g, 100 + g) for g in ([0, 5, 10] if small else [0, 5, 10, 15, 3, 12, 6, 9])]
    rows = {}
    with ige.handlers.cache():
        plan_all_goals(scene)
        for g, seed in reaches:
            y = synthetic_observations(scene, g, seed=seed, plans=plans)
            exact, t = timed(enumerate_posterior, goal_model, scene, y, max_plate_nesting=0)
            rows.setdefault(("enumerate", "-"), []).append((0.0, 0.0, t, float("nan")))
            for n in counts:
                for name, fn, kw in (("importance", importance, dict(num_samples=n)),
                                     ("smc", smc, dict(num_particles=n, rejuvenate=True))):
                    post, t = timed(fn, goal_model, scene, y, seed=seed, max_plate_nesting=0, **kw)
                    d = float(tv(post.step_probs("goal"), exact.step_probs("goal")).max())
                    z = abs(post.log_evidence - exact.log_evidence) / post.log_evidence_se
                    per_frame = (float(post.diagnostics["step_seconds"].mean()) * 1e3 if name == "smc"
                                 else float("nan"))
                    rows.setdefault((name, n), []).append((d, z, t, per_frame))
    print(f"\n## 1. Discrete targets: accuracy against time ({len(reaches)} reaches, "
          f"{scene.frames} frames)\n")
    print("| method | particles | max-frame TV vs enumeration (mean, max) | abs log Z error / SE (mean) "
          "| wall time (s, mean) | SMC ms per frame |")
    print("|---|---|---|---|---|---|")
    for (name, n), r in rows.items():
        r = np.array(r)
        print(f"| {name} | {n} | {r[:, 0].mean():.4f}, {r[:, 0].max():.4f} | {r[:, 1].mean():.2f} | "
              f"{r[:, 2].mean():.3f} | {'' if np.isnan(r[:, 3]).all() else f'{r[:, 3].mean():.2f}'} |")


def continuous(scene, plans, small):
    n_reaches = 3 if small else 20
    rng = np.random.default_rng(7)
    lo, hi, _ = table_rectangle(scene)
    frames = [int(round(f * scene.frames)) - 1 for f in (0.25, 0.5, 0.75, 1.0)]
    settings = {"importance": dict(num_samples=64 if small else 256),
                "smc": dict(num_particles=32 if small else 64, num_islands=4, rejuvenate=True,
                            ess_threshold=0.3)}
    errors = {m: [] for m in settings}
    times = {m: [] for m in settings}
    planned = {m: [] for m in settings}
    for r in range(n_reaches):
        truth = rng.uniform(lo.numpy(), hi.numpy())
        y = synthetic_reach_to(scene, truth, seed=1000 + r,
                               bank=PlanBank(scene.body, seeds=(plans, scene.targets)))
        for m, kw in settings.items():
            bank = PlanBank(scene.body, seeds=(plans, scene.targets))
            fn = importance if m == "importance" else smc
            post, t = timed(fn, reaching_continuous_model, scene, y, bank, seed=r, max_plate_nesting=0, **kw)
            means = post.diagnostics["step_means"]["target"].numpy()
            errors[m].append(np.linalg.norm(means[frames] - truth, axis=-1) * 100)
            times[m].append(t)
            planned[m].append(bank.planned)
        print(f"  reach {r}: truth {np.round(truth, 3)}; final errors (cm) "
              + ", ".join(f"{m} {errors[m][-1][-1]:.2f}" for m in settings), file=sys.stderr)
    print(f"\n## 2. Continuous targets ({n_reaches} synthetic reaches to uniform table points)\n")
    print("Error of the posterior-mean target against the truth, cm (mean / median over reaches):\n")
    print("| method | particles | 25% | 50% | 75% | 100% | time per reach (s, planning included) "
          "| plans per reach |")
    print("|---|---|---|---|---|---|---|---|")
    for m, kw in settings.items():
        e = np.array(errors[m])
        n = kw.get("num_samples", kw.get("num_particles"))
        cells = " | ".join(f"{e[:, k].mean():.2f} / {np.median(e[:, k]):.2f}" for k in range(4))
        print(f"| {m} | {n} | {cells} | {np.mean(times[m]):.1f} | {np.mean(planned[m]):.0f} |")


def noise_scale(scene, plans, small):
    cases = [(9, 2.0)] if small else [(9, 0.6), (2, 1.0), (13, 2.0), (6, 3.0)]
    print("\n## 3. Observation-noise scale inferred jointly with the target\n")
    print("| true target | true scale | method | particles | P(true target) | posterior mean scale "
          "| time (s) |")
    print("|---|---|---|---|---|---|---|")
    for g, s in cases:
        noisier = dataclasses.replace(scene, observation_noise=s * scene.observation_noise)
        y = synthetic_observations(noisier, g, seed=50 + g, plans=plans)
        methods = (("importance", importance, dict(num_samples=500 if small else 2000, batch_size=250)),
                   ("smc", smc, dict(num_particles=120 if small else 200, num_islands=4, rejuvenate=True,
                                     batch_size=200)))
        for m, fn, kw in methods:
            post, t = timed(fn, reaching_noise_model, scene, y, plans, seed=0, max_plate_nesting=0, **kw)
            n = kw.get("num_samples", kw.get("num_particles"))
            print(f"| {g} | {s} | {m} | {n} | {float(post.probs('goal')[g]):.3f} | "
                  f"{float(post.mean('noise_scale')):.2f} | {t:.1f} |")


def lock_in(scene, plans, small):
    """The reach (of 160 seeds) whose P(true target) dips lowest, towards a neighbouring target
    (adjacent or diagonal), before settling; by SMC with and without rejuvenation over 10 filter
    seeds."""
    best = None
    for seed in range(32 if small else 160):
        g = seed % 16
        y = synthetic_observations(scene, g, seed=7000 + seed, plans=plans)
        p = online_posterior(scene, y, plans).numpy()
        t = 10 + int(p[10:, g].argmin())
        (r1, c1), (r2, c2) = target_row_col(g), target_row_col(int(p[t].argmax()))
        neighbour = max(abs(r1 - r2), abs(c1 - c2)) == 1
        if neighbour and p[-1, g] > 0.99 and (best is None or p[t, g] < best[0]):
            best = (p[t, g], g, seed, y, t, int(p[t].argmax()))
    low, g, seed, y, t_low, other = best
    (r1, c1), (r2, c2) = target_row_col(g), target_row_col(other)
    n, seeds = 40, range(3 if small else 10)
    print("\n## 4. No lock-in: a reach whose posterior first leans to a neighbouring target\n")
    print(f"Target {g} (row {r1}, col {c1}), reach seed {7000 + seed}: at frame {t_low} enumeration gives "
          f"P(true) = {low:.1e}, leaning to target {other} (row {r2}, col {c2}); it settles on the true "
          f"target by the end. SMC with {n} particles (4 islands), resampling at every frame (ESS "
          f"threshold 1, as a bootstrap filter), {len(seeds)} filter seeds:\n")
    print("| method | runs ending with P(true) > 0.5 | final P(true) (mean) | settling frame (median) "
          "| log Z (mean) |")
    print("|---|---|---|---|---|")
    with ige.handlers.cache():
        exact = enumerate_posterior(goal_model, scene, y, max_plate_nesting=0)
        sp = exact.step_probs("goal").numpy()
        print(f"| enumerate | - | {sp[-1, g]:.3f} | {settling_frame(sp, g)} | {exact.log_evidence:.2f} |")
        for rej in (False, True):
            finals, settle, logz = [], [], []
            for s in seeds:
                post = smc(goal_model, scene, y, num_particles=n, num_islands=4, seed=s, rejuvenate=rej,
                           ess_threshold=1.0, max_plate_nesting=0)
                sp = post.step_probs("goal").numpy()
                finals.append(sp[-1, g])
                settle.append(settling_frame(sp, g))
                logz.append(post.log_evidence)
            print(f"| smc, rejuvenate={rej} | {sum(f > 0.5 for f in finals)}/{len(finals)} | "
                  f"{np.mean(finals):.3f} | {np.median(settle):.0f} | {np.mean(logz):.2f} |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", help="few reaches and particles (a smoke run)")
    parser.add_argument("--sections", default="1,2,3,4", help="comma-separated section numbers")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="torch intra-op threads around the work (default 1, as the ppl-ige commands)")
    args = parser.parse_args(argv)
    small = args.small or os.environ.get("PPL_IGE_SMALL") == "1"
    with torch_threads(args.torch_threads):
        scene = ReachingScene.default()
        plans, t = timed(plan_all_goals, scene)
        print(f"# Inference benchmark (torch threads: {torch.get_num_threads()}; 16 plans in {t:.2f} s)")
        sections = {"1": discrete, "2": continuous, "3": noise_scale, "4": lock_in}
        for key in args.sections.split(","):
            sections[key.strip()](scene, plans, small)


if __name__ == "__main__":
    main()
