"""Reaching at people's pace: the timed goal model (onset and duration inferred) against its
fixed-timing lesion and today's model, on the built-in reaching scene.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_timing.py [--part understood|anova|evidence|outside|cost]
                                           [--repeats 7] [--figure docs/timing.png]  (--part repeatable)

Parts (all by default; about 2 minutes on 2 slow shared cores):

* ``understood``: minimum-jerk reaches (Flash & Hogan) at 0.4, 0.7, 1.0 and 1.5 s to 8 targets,
  the i-th after ``linspace(0, 0.5, 8)[i]`` s at rest and with a 0.5 s hold, 8 mm noise. Per
  duration and model (free timing, fixed-timing lesion): how many of 8 settle (the true target
  stays the MAP from then on) before the hand arrives, how many end on the true target, and the
  median of settling frame minus arrival frame. Draws ``--figure``.
* ``anova``: the report's experiment (80 reaches, online inference) for (model, pace) in
  (today, scene), (free, scene), (fixed, scene), (free, people), (fixed, people), and the
  two-way ANOVA of the settling frame on row and side against ``REPORT_ANOVA``: on the 16
  per-target means (F(3, 11), F(1, 11); row and side are properties of the target), the mixed
  model with the target as grouping factor (Wald chi-square), and, for comparison only, every
  reach as a unit (F(3, 75), pseudo-replicated, as the report did).
* ``evidence``: per reach, log evidence of the free model minus the fixed lesion after the last
  frame, for iLQG reaches at the scene's pace and at people's pace (both made by the compared
  models' own plans: recoveries, checks of the inference) and the minimum-jerk reaches (made by
  neither). (``evidence`` reuses ``anova``'s and ``understood``'s runs; run alone it makes them.)
* ``outside``: free against fixed timing on data neither model generated: minimum-jerk reaches
  to all 16 targets, 5 each, duration uniform on 0.4-1.3 s and rest uniform on 0-0.5 s (seeded,
  off the model's duration grid), 0.3 s hold, 8 mm noise; the unit is the target (per-target
  mean log-evidence difference; sign and Wilcoxon signed-rank tests over the 16 targets), plus
  per model how many reaches settle before arrival and end on the true target.
* ``cost``: wall time per frame (medians of ``--repeats``) of today's fast path and Pyro
  enumeration against the timed model's, on a 120-frame iLQG reach and a 250-frame minimum-jerk
  recording; the one-off planning and filter-table times; the same for the coarser grid the scene
  had before (onsets every 10 frames, 672 hypotheses), as a baseline in the same run.

The hand starts at the scene's start pose (``scene.hand_start()``) in every reach.
"""

from __future__ import annotations

import argparse
import datetime
import statistics
import time

import numpy as np
from tqdm import tqdm

import ppl_ige as ige
from ppl_ige.goals import (
    enumerated_posterior,
    online_posterior,
    plan_all_goals,
    settling_frame,
    synthetic_observations,
)
from ppl_ige.goals.timing import TimedTables, plan_timed, timed_goal_model, timed_posterior
from ppl_ige.inference import enumerate_posterior
from ppl_ige.models.reaching.experiment import REPORT_ANOVA, anova_row_side, mixed_row_side, run_experiment
from ppl_ige.models.reaching.minimum_jerk import minimum_jerk_reach
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.threads import torch_threads

DURATIONS_S = (0.4, 0.7, 1.0, 1.5)
TARGETS = (0, 2, 5, 7, 8, 10, 13, 15)
RESTS_S = np.linspace(0, 0.5, 8)
HOLD_S = 0.5
NOISE_M = 0.008
RUNS = (("today", "scene"), ("free", "scene"), ("fixed", "scene"), ("free", "people"), ("fixed", "people"))


# ----------------------------------------------------------------------------- 1. understood


def minimum_jerk_trials(scene, timed):
    """The 32 minimum-jerk reaches under the free model and the fixed lesion: a list of dicts."""
    rows = []
    dt = scene.body.dt
    cases = [(d, i, g) for d in DURATIONS_S for i, g in enumerate(TARGETS)]
    for d, i, g in tqdm(cases, desc="minimum-jerk reaches"):
        seed = 1000 * int(round(d * 10)) + g
        y, arrival = minimum_jerk_reach(scene.hand_start(), scene.targets[g], d, float(RESTS_S[i]), HOLD_S,
                                        dt, NOISE_M, seed)
        row = dict(duration_s=d, target=g, rest_s=float(RESTS_S[i]), arrival=arrival, frames=len(y))
        for model in ("free", "fixed"):
            post = timed_posterior(scene, y, timed, fixed=model == "fixed")
            probs = post.goal.numpy()
            row[f"{model}_settle"] = settling_frame(probs, g)
            row[f"{model}_final"] = bool(probs[-1].argmax() == g)
            row[f"{model}_logev"] = float(post.log_evidence[-1])
        rows.append(row)
    return rows


def report_understood(rows):
    print("\n## 1. Understood before it ends (minimum-jerk reaches, 8 targets per duration)\n")
    print("| duration (s) | model | settles before arrival | final MAP correct "
          "| median settle - arrival (frames) | arrival frames |")
    print("|---|---|---|---|---|---|")
    ok = True
    for d in DURATIONS_S:
        sub = [r for r in rows if r["duration_s"] == d]
        arr = [r["arrival"] for r in sub]
        for model in ("free", "fixed"):
            before = sum(r[f"{model}_settle"] < r["arrival"] for r in sub)
            final = sum(r[f"{model}_final"] for r in sub)
            lead = np.median([r[f"{model}_settle"] - r["arrival"] for r in sub])
            if model == "free":
                ok &= before >= 7 and final == 8
            print(f"| {d} | {model} | {before}/8 | {final}/8 | {lead:+.1f} | {min(arr)}-{max(arr)} |")
    print(f"\nTarget (free settles before arrival >= 7/8 at every duration, final MAP 8/8): "
          f"{'MET' if ok else 'NOT MET'}")


def draw_figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    rng = np.random.default_rng(0)
    colors = {"free": "tab:blue", "fixed": "tab:orange"}
    labels = {"free": "free timing (onset, duration inferred)",
              "fixed": "fixed timing (lesion: onset 0, 1.19 s)"}
    for k, d in enumerate(DURATIONS_S):
        sub = [r for r in rows if r["duration_s"] == d]
        for s, model in ((-0.18, "free"), (0.18, "fixed")):
            v = np.array([r[f"{model}_settle"] - r["arrival"] for r in sub], dtype=float)
            x = k + s
            ax.boxplot([v], positions=[x], widths=0.28, showfliers=False,
                       medianprops=dict(color=colors[model]), boxprops=dict(color=colors[model]),
                       whiskerprops=dict(color=colors[model]), capprops=dict(color=colors[model]))
            ax.scatter(x + rng.uniform(-0.07, 0.07, len(v)), v, s=18, color=colors[model], alpha=0.8,
                       label=labels[model] if k == 0 else None, zorder=3)
    ax.axhline(0, color="k", lw=1, ls="--")
    ax.text(-0.45, 2, "hand arrives", ha="left", va="bottom", fontsize=8)
    never = int(round(HOLD_S / 0.01)) + 1
    ax.axhline(never, color="grey", lw=0.8, ls=":")
    ax.text(1.5, never - 2, "never settled (final MAP wrong)", ha="center", va="top", fontsize=8,
            color="grey")
    ax.set_xticks(range(len(DURATIONS_S)), [f"{d} s" for d in DURATIONS_S])
    ax.set_xlabel("movement duration of the minimum-jerk reach")
    ax.set_ylabel("settling frame - arrival frame (frames of 10 ms)\n< 0: understood before the hand arrives")
    ax.set_title("When is the goal understood? 8 minimum-jerk reaches per duration")
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"\nfigure: {path}")


# ----------------------------------------------------------------------------- 2. ANOVA


def run_anova(scene, reaches):
    dfs = {}
    for model, pace in tqdm(RUNS, desc="experiments"):
        t0 = time.perf_counter()
        dfs[(model, pace)] = run_experiment(scene, reaches_per_target=reaches, seed=0, method="online",
                                            model=model, pace=pace, progress=False)[0]
        dfs[(model, pace)].attrs["wall_s"] = time.perf_counter() - t0
    return dfs


def report_anova(dfs):
    print("\n## 2. The report's ANOVA (settling frame ~ row + side, 5 reaches per target, online)\n")
    print("Unit: the target (16 per-target means; row and side are properties of the target). Mixed: MixedLM "
          "with the target as grouping factor, Wald chi-square. Trial-level: every reach as a unit, "
          "pseudo-replicated (the report's analysis), for comparison only.\n")
    r, s = REPORT_ANOVA["row"], REPORT_ANOVA["side"]
    print("| model, pace | row F (df), p | side F (df), p | mixed row chi2(3), p | mixed side chi2(1), p "
          "| trial-level row / side F (df), p | mean settling by row 0..3 | by side left / right | final MAP "
          "| wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    print(f"| report (trial-level) | | | | | {r['F']} ({r['df'][0]},{r['df'][1]}), p {r['p']} / "
          f"{s['F']} ({s['df'][0]},{s['df'][1]}), p {s['p']} | nearer faster | left faster | | |")
    for (model, pace), df in dfs.items():
        a, m, t = anova_row_side(df), mixed_row_side(df), anova_row_side(df, unit="trial")
        res, res_t = int(a.loc["Residual", "df"]), int(t.loc["Residual", "df"])
        by_row = df.groupby("row").settling_frame.mean().round(1).tolist()
        by_side = df.groupby("side").settling_frame.mean().round(1)
        print(f"| {model}, {pace} | {a.loc['C(row)', 'F']:.2f} (3,{res}), p {a.loc['C(row)', 'PR(>F)']:.3g} "
              f"| {a.loc['C(side)', 'F']:.2f} (1,{res}), p {a.loc['C(side)', 'PR(>F)']:.3g} "
              f"| {m.loc['C(row)', 'chi2']:.2f}, p {m.loc['C(row)', 'p']:.3g} "
              f"| {m.loc['C(side)', 'chi2']:.2f}, p {m.loc['C(side)', 'p']:.3g} "
              f"| {t.loc['C(row)', 'F']:.2f} (3,{res_t}), p {t.loc['C(row)', 'PR(>F)']:.3g} / "
              f"{t.loc['C(side)', 'F']:.2f} (1,{res_t}), p {t.loc['C(side)', 'PR(>F)']:.3g} "
              f"| {by_row} | {by_side['left']} / {by_side['right']} "
              f"| {int(df.final_correct.sum())}/{len(df)} | {df.attrs['wall_s']:.1f} |")
        nearer = all(a_ <= b_ for a_, b_ in zip(by_row, by_row[1:]))       # the report's gradient
        left = by_side["left"] < by_side["right"]
        rep_row = a.loc["C(row)", "PR(>F)"] < 0.05 and nearer
        rep_side = a.loc["C(side)", "PR(>F)"] < 0.05 and left
        print(f"|  ↳ reproduces (per-target, p < 0.05, the report's direction)? "
              f"| row: {'yes' if rep_row else 'no'} "
              f"({'nearer faster' if nearer else 'not nearer-faster'}) | side: {'yes' if rep_side else 'no'} "
              f"({'left' if left else 'right'} faster) | | | | | | | |")


# ----------------------------------------------------------------------------- 3. evidence


def report_evidence(dfs, mj_rows):
    print("\n## 3. Log evidence, free minus fixed, after the last frame (per reach)\n")
    print("| reaches | n | mean | median | min | max | free wins |")
    print("|---|---|---|---|---|---|---|")
    sets = []
    for pace, label in (("scene", "(a) recovery: iLQG, scene's pace (the fixed model's own plan)"),
                        ("people", "(b) recovery: iLQG, people's pace (the free model's own plans)")):
        free, fixed = dfs[("free", pace)], dfs[("fixed", pace)]
        assert (free.seed.values == fixed.seed.values).all()
        assert (free.frames.values == fixed.frames.values).all()
        sets.append((label, free.log_evidence.values - fixed.log_evidence.values))
    sets.append(("(c) outside the models: minimum-jerk (item 1, 32 reaches)",
                 np.array([r["free_logev"] - r["fixed_logev"] for r in mj_rows])))
    for label, d in sets:
        print(f"| {label} | {len(d)} | {d.mean():.1f} | {np.median(d):.1f} | {d.min():.1f} | {d.max():.1f} "
              f"| {np.mean(d > 0):.0%} ({int((d > 0).sum())}/{len(d)}) |")
    for d in DURATIONS_S:
        v = np.array([r["free_logev"] - r["fixed_logev"] for r in mj_rows if r["duration_s"] == d])
        print(f"|  ↳ minimum-jerk {d} s | {len(v)} | {v.mean():.1f} | {np.median(v):.1f} | {v.min():.1f} "
              f"| {v.max():.1f} | {int((v > 0).sum())}/{len(v)} |")


# ----------------------------------------------------------------------------- 3b. outside the models

OUTSIDE_DURATIONS_S = (0.4, 1.3)
OUTSIDE_RESTS_S = (0.0, 0.5)
OUTSIDE_HOLD_S = 0.3
OUTSIDE_REACHES = 5
OUTSIDE_SEED = 50_000
"""Seeds of the outside reaches: ``[OUTSIDE_SEED, target, rep]``, disjoint from every other part."""


def outside_trials(scene, timed):
    """Minimum-jerk reaches to every target at human-like durations (module docstring, ``outside``),
    under the free model and the fixed lesion: a list of dicts."""
    rows = []
    dt = scene.body.dt
    cases = [(g, r) for g in range(len(scene.targets)) for r in range(OUTSIDE_REACHES)]
    for g, r in tqdm(cases, desc="outside reaches"):
        rng = np.random.default_rng([OUTSIDE_SEED, g, r])
        duration, rest = rng.uniform(*OUTSIDE_DURATIONS_S), rng.uniform(*OUTSIDE_RESTS_S)
        y, arrival = minimum_jerk_reach(scene.hand_start(), scene.targets[g], duration, rest, OUTSIDE_HOLD_S,
                                        dt, NOISE_M, [OUTSIDE_SEED, g, r, 1])
        row = dict(target=g, rep=r, duration_s=duration, rest_s=rest, arrival=arrival, frames=len(y))
        for model in ("free", "fixed"):
            post = timed_posterior(scene, y, timed, fixed=model == "fixed")
            probs = post.goal.numpy()
            row[f"{model}_settle"] = settling_frame(probs, g)
            row[f"{model}_final"] = bool(probs[-1].argmax() == g)
            row[f"{model}_logev"] = float(post.log_evidence[-1])
        rows.append(row)
    return rows


def report_outside(rows):
    from scipy.stats import binomtest, wilcoxon

    print("\n## 3b. Free against fixed timing on reaches neither model made (minimum-jerk, 16 targets x "
          f"{OUTSIDE_REACHES})\n")
    d = np.array([r["free_logev"] - r["fixed_logev"] for r in rows])
    targets = sorted({r["target"] for r in rows})
    per_target = np.array([np.mean([r["free_logev"] - r["fixed_logev"] for r in rows if r["target"] == g])
                           for g in targets])
    wins = int((per_target > 0).sum())
    sign_p = binomtest(wins, len(per_target), 0.5).pvalue
    w_p = wilcoxon(per_target).pvalue
    print(f"durations {min(r['duration_s'] for r in rows):.2f}-{max(r['duration_s'] for r in rows):.2f} s, "
          f"rests {min(r['rest_s'] for r in rows):.2f}-{max(r['rest_s'] for r in rows):.2f} s, "
          f"{len(rows)} reaches\n")
    print("| figure | free | fixed |")
    print("|---|---|---|")
    before = {m: sum(r[f"{m}_settle"] < r["arrival"] for r in rows) for m in ("free", "fixed")}
    final = {m: sum(r[f"{m}_final"] for r in rows) for m in ("free", "fixed")}
    print(f"| settles before arrival | {before['free']}/{len(rows)} | {before['fixed']}/{len(rows)} |")
    print(f"| final MAP correct | {final['free']}/{len(rows)} | {final['fixed']}/{len(rows)} |")
    print(f"\nlog evidence free - fixed per reach: median {np.median(d):+.1f} nats (range {d.min():+.1f} to "
          f"{d.max():+.1f}), free better in {int((d > 0).sum())}/{len(d)} reaches")
    print(f"per target (the unit; mean over its {OUTSIDE_REACHES} reaches): median "
          f"{np.median(per_target):+.1f} nats (range {per_target.min():+.1f} to {per_target.max():+.1f}), "
          f"free better for {wins}/{len(targets)} targets; sign test p = {sign_p:.2g}, Wilcoxon signed-rank "
          f"(n = {len(targets)}) p = {w_p:.2g}")


# ----------------------------------------------------------------------------- 4. cost


def cost(scene, repeats):
    print(f"\n## 4. Cost (wall; median of {repeats} repeats, the methods of a table run in turn within each "
          "repeat; per frame = whole recording / frames)\n")
    dt = scene.body.dt
    rows = []
    with ige.handlers.cache():
        plans = plan_all_goals(scene)
        y120 = synthetic_observations(scene, 5, 7, plans=plans)
        # a 250-frame recording: 0.5 s rest, 1.5 s reach, 0.49 s hold
        y250, _ = minimum_jerk_reach(scene.hand_start(), scene.targets[10], 1.5, 0.5, 0.49, dt, NOISE_M, 11)
        assert len(y250) == 250, len(y250)
        grids = {}
        for name, grid in (("default", scene.timing_grid()),
                           ("coarse", scene.timing_grid(onset_step=10))):  # the grid before 2026-12-24
            timed = plan_timed(scene, grid)
            timed.tables(scene.sensor, scene.motion_noise, 250)
            grids[f"{name} {grid.n_durations}x{grid.n_onsets}"] = (grid, timed)
        recs = {"120-frame iLQG": y120, "250-frame minimum-jerk": y250}
        with torch_threads(1):
            for rec, y in recs.items():
                fns = {("today online_posterior", "-"): lambda y=y: online_posterior(scene, y, plans),
                       ("today enumerated_posterior", "-"): lambda y=y: enumerated_posterior(scene, y)}
                for g, (_, timed) in grids.items():
                    fns[("timed_posterior (free)", g)] = (
                        lambda y=y, timed=timed: timed_posterior(scene, y, timed))
                    fns[("timed_posterior (fixed)", g)] = (
                        lambda y=y, timed=timed: timed_posterior(scene, y, timed, fixed=True))
                    fns[("enumerate(timed_goal_model)", g)] = (
                        lambda y=y, timed=timed: enumerate_posterior(timed_goal_model, scene, y, timed,
                                                                 max_plate_nesting=0))
                failed = {}
                for key, fn in list(fns.items()):          # warm-up; drop what cannot read the recording
                    try:
                        fn()
                    except Exception as e:  # today's model reads at most scene.frames frames
                        failed[key] = f"{type(e).__name__}: {str(e).splitlines()[0][:80]}".replace("|", "/")
                        del fns[key]
                times = {key: [] for key in fns}
                for _ in tqdm(range(repeats), desc=f"cost, {rec}"):
                    for key, fn in fns.items():
                        t0 = time.perf_counter()
                        fn()
                        times[key].append(time.perf_counter() - t0)
                for key in list(failed) + list(times):
                    t = statistics.median(times[key]) if key in times else None
                    rows.append((rec, key[0], key[1], t, len(y), failed.get(key)))
    today = {(rec, label): t / n for rec, label, _, t, n, _ in rows
             if label.startswith("today") and t is not None}
    print("| recording | method | grid (J x O) | whole (ms) | per frame (us) | new / today per frame |")
    print("|---|---|---|---|---|---|")
    for rec, label, g, t, n, err in rows:
        if t is None:
            print(f"| {rec} | {label} | - | not possible: {err} | | |")
            continue
        ratio = ""
        if not label.startswith("today"):
            key = "today online_posterior" if label.startswith("timed") else "today enumerated_posterior"
            if (rec, key) in today:
                ratio = f"{t / n / today[(rec, key)]:.2f}"
            else:
                ratio = f"{t / n / today[('120-frame iLQG', key)]:.2f} (vs today's at 120 frames)"
        print(f"| {rec} | {label} | {g} | {1e3 * t:.1f} | {1e6 * t / n:.0f} | {ratio} |")

    print(f"\nOne-off costs (planning cold: a fresh ige.handlers.cache() each time; median of {repeats}, "
          "in turn within each repeat):\n")
    fns = {"plan_all_goals (16 iLQG plans, 119 steps)": ("-", lambda: plan_all_goals(scene))}
    for g, (grid, timed) in grids.items():
        label = f"{g}, durations {list(grid.durations)}"
        fns[f"plan_timed ({grid.n_durations} x 16 plans incl. the base, holds) [{g}]"] = (
            label, lambda grid=grid: plan_timed(scene, grid))
        fns[f"timed.tables(sensor, motion_noise, 250) build [{g}]"] = (
            label, lambda timed=timed: TimedTables(timed, scene.sensor, scene.motion_noise, 250))
    times = {k: [] for k in fns}
    for _ in tqdm(range(repeats), desc="cost, one-off"):
        for k, (_, fn) in fns.items():
            with ige.handlers.cache():
                t0 = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t0)
    base = statistics.median(times["plan_all_goals (16 iLQG plans, 119 steps)"])
    print("| what | grid | median (s) | min (s) | ratio to plan_all_goals |")
    print("|---|---|---|---|---|")
    for k, (label, _) in fns.items():
        t = statistics.median(times[k])
        print(f"| {k.split(' [')[0]} | {label} | {t:.3f} | {min(times[k]):.3f} | {t / base:.1f} |")


# ----------------------------------------------------------------------------- the start pose


def centred_start_scene(scene):
    """The scene with the hand at rest in front of the grid's centre line, 8 cm nearer than row 0,
    at the scene's start height (bounded IK from the scene's start pose): distance then grows
    with the row, and left and right are mirror images."""
    import dataclasses

    from ppl_ige.physics.reachability import reachability

    xy = scene.targets[:, :2]
    point = np.array([xy[:, 0].min() - 0.08, xy[:, 1].mean(), scene.hand_start()[2]])
    ik = reachability(scene.body.model, scene.sites[0], point[None], qpos0=np.asarray(scene.start_pose))
    if not ik.reachable[0]:
        raise RuntimeError(f"the centred start {point} is out of reach ({ik.distance[0]:.3f} m)")
    pose = tuple(float(v) for v in ik.qpos[0][: len(scene.start_pose)])
    return dataclasses.replace(scene, start_pose=pose)


# ----------------------------------------------------------------------------- main


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", action="append", choices=("understood", "anova", "evidence", "outside", "cost"),
                    help="run only these parts (repeatable); default all")
    ap.add_argument("--repeats", type=int, default=7, help="timing repeats (median), >= 1")
    ap.add_argument("--reaches", type=int, default=5, help="reaches per target in the ANOVA experiments")
    ap.add_argument("--figure", default="docs/timing.png", help="where to draw part 1's figure ('' for none)")
    ap.add_argument("--start", choices=("scene", "centred"), default="scene",
                    help="the hand's start: the scene's pose (left of the grid, beside row 0), or at rest in "
                         "front of the grid's centre line 8 cm nearer than row 0 (centred_start_scene)")
    args = ap.parse_args(argv)
    parts = set(args.part or ("understood", "anova", "evidence", "outside", "cost"))
    t_start = time.perf_counter()
    print(f"# bench_timing: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M:%S} UTC, parts "
          f"{sorted(parts)}")
    scene = ReachingScene.default()
    if args.start == "centred":
        scene = centred_start_scene(scene)
    grid = scene.timing_grid()
    print(f"grid: durations {list(grid.durations)} frames of {scene.body.dt} s, onsets {list(grid.onsets)}; "
          f"hand starts at {np.round(scene.hand_start(), 3).tolist()} ({args.start} start pose)")
    mj_rows = dfs = None
    if parts & {"understood", "evidence"}:
        with ige.handlers.cache(), torch_threads(1):
            timed = plan_timed(scene, grid)
            mj_rows = minimum_jerk_trials(scene, timed)
    if "understood" in parts:
        report_understood(mj_rows)
        if args.figure:
            draw_figure(mj_rows, args.figure)
    if parts & {"anova", "evidence"}:
        with torch_threads(1):
            dfs = run_anova(scene, args.reaches)
    if "anova" in parts:
        report_anova(dfs)
    if "evidence" in parts:
        report_evidence(dfs, mj_rows)
    if "outside" in parts:
        with ige.handlers.cache(), torch_threads(1):
            report_outside(outside_trials(scene, plan_timed(scene, grid)))
    if "cost" in parts:
        cost(scene, args.repeats)
    print(f"\ntotal wall: {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
