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

Every timing is taken ``--repeats`` times (at least 3; the accuracy figures are seeded and must
come out identical in every repeat: the script prints a NOTE where they do not) and printed as
median (min-max) over the repeats (after an uncounted warm-up in section 1), beside a baseline
of the same run: enumeration in section 1, importance sampling in sections 2 and 3 (ratios
paired by repeat). Wall and process CPU seconds are both printed.

Run:  python benchmarks/bench_inference.py [--small] [--sections 1,2,3,4] [--repeats 3]
                                           [--continuous-reaches 20]

(``--small`` or ``PPL_IGE_SMALL=1`` gives a smoke run: unset ``PPL_IGE_SMALL`` for the benchmark.)
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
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
    """``fn(*args, **kwargs)``, its wall seconds and its process CPU seconds."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0, time.process_time() - c0


def spread(values, digits=3) -> str:
    """``median (min-max)`` of ``values``."""
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


def paired(values, baseline) -> str:
    """``median (min-max)`` of ``values / baseline``, paired by repeat."""
    return spread([v / b for v, b in zip(values, baseline)], 2)


def same_in_every_repeat(name, per_repeat):
    """Say so (a line in the output) where seeded accuracy figures, one tuple per repeat, differ
    between repeats: the tables print the first repeat's."""
    def flat(x):
        parts = x if isinstance(x, tuple) else (x,)
        return np.concatenate([np.ravel(np.asarray(p, dtype=float)) for p in parts])

    first = flat(per_repeat[0])
    if any(not np.array_equal(flat(x), first, equal_nan=True) for x in per_repeat[1:]):
        print(f"NOTE {name}: the seeded accuracy figures DIFFER between repeats: {per_repeat}")


def _discrete_once(scene, plans, counts, reaches):
    """One pass over the reaches: {(method, particles): [(TV, |dlogZ|/SE, wall, CPU, ms/frame)]}."""
    rows = {}
    with ige.handlers.cache():
        plan_all_goals(scene)
        for g, seed in reaches:
            y = synthetic_observations(scene, g, seed=seed, plans=plans)
            exact, t, c = timed(enumerate_posterior, goal_model, scene, y, max_plate_nesting=0)
            rows.setdefault(("enumerate", "-"), []).append((0.0, 0.0, t, c, float("nan")))
            for n in counts:
                for name, fn, kw in (("importance", importance, dict(num_samples=n)),
                                     ("smc", smc, dict(num_particles=n, rejuvenate=True))):
                    post, t, c = timed(fn, goal_model, scene, y, seed=seed, max_plate_nesting=0, **kw)
                    d = float(tv(post.step_probs("goal"), exact.step_probs("goal")).max())
                    z = abs(post.log_evidence - exact.log_evidence) / post.log_evidence_se
                    per_frame = (float(post.diagnostics["step_seconds"].mean()) * 1e3 if name == "smc"
                                 else float("nan"))
                    rows.setdefault((name, n), []).append((d, z, t, c, per_frame))
    return {k: np.array(v) for k, v in rows.items()}


def discrete(scene, plans, small, repeats):
    counts = [200, 2000] if small else [200, 2000, 20_000]
    reaches = [(g, 100 + g) for g in ([0, 5, 10] if small else [0, 5, 10, 15, 3, 12, 6, 9])]
    _discrete_once(scene, plans, counts[:1], reaches[:1])  # warm-up (first calls), not counted
    runs = [_discrete_once(scene, plans, counts, reaches) for _ in range(repeats)]
    base = [r[("enumerate", "-")][:, 2].mean() for r in runs]
    print(f"\n## 1. Discrete targets: accuracy against time ({len(reaches)} reaches, "
          f"{scene.frames} frames; {repeats} repeats)\n")
    print("Wall and CPU: each repeat's mean over the reaches, median (min-max) over the repeats; "
          "'/ enumerate': the wall over enumeration's in the same repeat. The SMC column is the "
          "offline run's recorded step time over its frames (not a frame's latency).\n")
    print("| method | particles | max-frame TV vs enumeration (mean, max) | abs log Z error / SE (mean) "
          "| wall time (s) | / enumerate, paired | CPU time (s) | SMC offline ms per frame |")
    print("|---|---|---|---|---|---|---|---|")
    for key in runs[0]:
        same_in_every_repeat(f"section 1 {key}", [r[key][:, :2] for r in runs])
        r = runs[0][key]
        walls = [x[key][:, 2].mean() for x in runs]
        smc_ms = "" if np.isnan(r[:, 4]).all() else spread([x[key][:, 4].mean() for x in runs], 2)
        print(f"| {key[0]} | {key[1]} | {r[:, 0].mean():.4f}, {r[:, 0].max():.4f} | {r[:, 1].mean():.2f} | "
              f"{spread(walls)} | {paired(walls, base)} | "
              f"{spread([x[key][:, 3].mean() for x in runs])} | {smc_ms} |")


def _continuous_once(scene, plans, settings, n_reaches):
    """One pass: per method, the errors (reaches x 4), walls, CPU seconds and new plans per reach."""
    rng = np.random.default_rng(7)
    lo, hi, _ = table_rectangle(scene)
    frames = [int(round(f * scene.frames)) - 1 for f in (0.25, 0.5, 0.75, 1.0)]
    out = {m: dict(errors=[], wall=[], cpu=[], planned=[]) for m in settings}
    for r in range(n_reaches):
        truth = rng.uniform(lo.numpy(), hi.numpy())
        y = synthetic_reach_to(scene, truth, seed=1000 + r,
                               bank=PlanBank(scene.body, seeds=(plans, scene.targets)))
        for m, kw in settings.items():
            bank = PlanBank(scene.body, seeds=(plans, scene.targets))
            fn = importance if m == "importance" else smc
            post, t, c = timed(fn, reaching_continuous_model, scene, y, bank, seed=r, max_plate_nesting=0,
                               **kw)
            means = post.diagnostics["step_means"]["target"].numpy()
            out[m]["errors"].append(np.linalg.norm(means[frames] - truth, axis=-1) * 100)
            out[m]["wall"].append(t)
            out[m]["cpu"].append(c)
            out[m]["planned"].append(bank.planned)
        print(f"  reach {r}: truth {np.round(truth, 3)}; final errors (cm) "
              + ", ".join(f"{m} {out[m]['errors'][-1][-1]:.2f}" for m in settings), file=sys.stderr)
    return out


def continuous(scene, plans, small, repeats, n_reaches=None):
    n_reaches = n_reaches or (3 if small else 20)
    settings = {"importance": dict(num_samples=64 if small else 256),
                "smc": dict(num_particles=32 if small else 64, num_islands=4, rejuvenate=True,
                            ess_threshold=0.3)}
    runs = [_continuous_once(scene, plans, settings, n_reaches) for _ in range(repeats)]
    print(f"\n## 2. Continuous targets ({n_reaches} synthetic reaches to uniform table points; "
          f"{repeats} repeats)\n")
    print("Error of the posterior-mean target against the truth, cm (mean / median over reaches); "
          "time per reach (planning included): each repeat's mean over the reaches, median (min-max) "
          "over the repeats, and over importance sampling's in the same repeat:\n")
    print("| method | particles | 25% | 50% | 75% | 100% | wall per reach (s) | / importance, paired "
          "| CPU per reach (s) | plans per reach |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    base = [np.mean(run["importance"]["wall"]) for run in runs]
    for m, kw in settings.items():
        same_in_every_repeat(f"section 2 {m}", [(run[m]["errors"], run[m]["planned"]) for run in runs])
        e = np.array(runs[0][m]["errors"])
        n = kw.get("num_samples", kw.get("num_particles"))
        cells = " | ".join(f"{e[:, k].mean():.2f} / {np.median(e[:, k]):.2f}" for k in range(4))
        walls = [np.mean(run[m]["wall"]) for run in runs]
        print(f"| {m} | {n} | {cells} | {spread(walls, 1)} | {paired(walls, base)} "
              f"| {spread([np.mean(run[m]['cpu']) for run in runs], 1)} "
              f"| {np.mean(runs[0][m]['planned']):.0f} |")


def noise_scale(scene, plans, small, repeats):
    cases = [(9, 2.0)] if small else [(9, 0.6), (2, 1.0), (13, 2.0), (6, 3.0)]
    print(f"\n## 3. Observation-noise scale inferred jointly with the target ({repeats} repeats)\n")
    print("Time: median (min-max) over the repeats; '/ importance': over importance sampling's time on the "
          "same reach in the same repeat.\n")
    print("| true target | true scale | method | particles | P(true target) | posterior mean scale "
          "| wall (s) | / importance, paired | CPU (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for g, s in cases:
        noisier = dataclasses.replace(scene, observation_noise=s * scene.observation_noise)
        y = synthetic_observations(noisier, g, seed=50 + g, plans=plans)
        methods = (("importance", importance, dict(num_samples=500 if small else 2000, batch_size=250)),
                   ("smc", smc, dict(num_particles=120 if small else 200, num_islands=4, rejuvenate=True,
                                     batch_size=200)))
        res = {m: [] for m, _, _ in methods}
        for _ in range(repeats):
            for m, fn, kw in methods:
                post, t, c = timed(fn, reaching_noise_model, scene, y, plans, seed=0, max_plate_nesting=0,
                                   **kw)
                res[m].append((float(post.probs("goal")[g]), float(post.mean("noise_scale")), t, c))
        base = [x[2] for x in res["importance"]]
        for m, _, kw in methods:
            same_in_every_repeat(f"section 3 {g} {m}", [x[:2] for x in res[m]])
            n = kw.get("num_samples", kw.get("num_particles"))
            walls = [x[2] for x in res[m]]
            print(f"| {g} | {s} | {m} | {n} | {res[m][0][0]:.3f} | {res[m][0][1]:.2f} | {spread(walls, 1)} | "
                  f"{paired(walls, base)} | {spread([x[3] for x in res[m]], 1)} |")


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
    parser.add_argument("--repeats", type=int, default=3, help="repeats of every timing (at least 3)")
    parser.add_argument("--continuous-reaches", type=int, default=None,
                        help="reaches of section 2 (default 20; 3 with --small)")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="torch intra-op threads around the work (default 1, as the ppl-ige commands)")
    args = parser.parse_args(argv)
    small = args.small or os.environ.get("PPL_IGE_SMALL") == "1"
    if args.repeats < 3 and not small:
        parser.error("--repeats must be at least 3 (a smoke run, --small, may use fewer)")
    load = lambda: " ".join(f"{x:.1f}" for x in os.getloadavg())  # noqa: E731
    with torch_threads(args.torch_threads):
        print(f"# Inference benchmark ({datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
              f"load average {load()}; torch threads: {torch.get_num_threads()}; repeats {args.repeats}"
              f"{'; small' if small else ''})")
        scene = ReachingScene.default()
        plans, t, c = timed(plan_all_goals, scene)
        print(f"16 plans in {t:.2f} s ({c:.2f} s CPU)")
        sections = {"1": lambda: discrete(scene, plans, small, args.repeats),
                    "2": lambda: continuous(scene, plans, small, args.repeats, args.continuous_reaches),
                    "3": lambda: noise_scale(scene, plans, small, args.repeats),
                    "4": lambda: lock_in(scene, plans, small)}
        for key in args.sections.split(","):
            sections[key.strip()]()
        print(f"\nload average at the end: {load()}")


if __name__ == "__main__":
    main()
