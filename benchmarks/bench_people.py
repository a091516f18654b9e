"""The models held against people (Baker et al. 2017): what the comparison costs, its intervals'
coverage where the truth is known, and the best beta out of sample.

    python benchmarks/bench_people.py [--threads 1] [--data DIR] [--boot 1000] [--datasets 1000]
                                      [--part timing|coverage|held-out ...] [--repeats 3]

Parts (all by default):

* ``timing``: (a) planning and inferring Experiment 1 once (78 scenarios, beta 2.5), for each of
  the three models; (b) the whole comparison of ``ppl-ige food-trucks --compare-people``: three
  models, the authors' 20 betas, ``--boot`` resamples of subjects and scenarios, the
  cross-validation; (c) the statistics alone. ``--repeats`` times (at least 3): wall and CPU
  seconds, median (min-max), and the ratios (b)/(a) and (c)/(a) paired by repeat.
* ``coverage``: synthetic people (:mod:`models.btom.people.synthetic`) from the authors' BToM
  predictions at their beta, with the noise levels estimated from the real ratings by moments,
  in each experiment's design (Experiment 1: 16 subjects x 73 scenarios x 3 options, desires and
  beliefs; Experiment 2: 176 x 19 x 6); ``--datasets`` data sets each, ``--boot`` resamples;
  per interval method the coverage of the true r with its Clopper-Pearson 95% interval, the
  misses below and above, the median width.
* ``held-out``: every model against people in both experiments (``compare_with_people``): r at
  the authors' beta with the crossed basic-t interval and where r sits in its bootstrap, the
  in-sample best beta, and the best beta fitted on one half of the subjects (10 seeded halvings,
  each both ways), on all but one fold of scenarios (Experiment 1: the seven groups; Experiment
  2: each scenario), and on both, scored on the held-out subjects / scenarios, beside the
  authors' beta scored on the same evaluation data.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numpy as np

from ppl_ige.models.btom.data import load_exp1, load_exp2, load_motion_heuristic, load_people
from ppl_ige.models.btom.people.against import analysed_scenarios, exp2_in_release_order
from ppl_ige.models.btom.people.comparison import DEFAULT_BETA, MODELS, compare_with_people
from ppl_ige.models.btom.people.resampling import _select
from ppl_ige.models.btom.people.synthetic import INTERVALS, coverage, noise_levels
from ppl_ige.models.btom.trucks.experiment import run_experiment1
from ppl_ige.threads import torch_threads

PARTS = ("timing", "coverage", "held-out")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="BToM data directory (default: as ppl-ige finds it)")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1)")
    parser.add_argument("--boot", type=int, default=1000, help="bootstrap resamples (default 1000)")
    parser.add_argument("--datasets", type=int, default=1000,
                        help="synthetic data sets per design (default 1000)")
    parser.add_argument("--part", action="append", choices=PARTS, help="run only these parts (repeatable)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of the timing part (at least 3)")
    args = parser.parse_args()
    if args.repeats < 3:
        parser.error("--repeats must be at least 3")
    parts = set(args.part or PARTS)
    print(f"# bench_people {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, load average "
          f"{_load()}; machine: {platform.processor() or platform.machine()}, torch threads {args.threads}")
    with torch_threads(args.threads):
        if "timing" in parts:
            timing(args)
        if "coverage" in parts:
            coverage_part(args)
        if "held-out" in parts:
            held_out(args)
    print(f"\nload average at the end: {_load()}")


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def spread(values, digits=2) -> str:
    """``median (min-max)`` of ``values``."""
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


def _timing_once(args, data, people) -> dict:
    """One repeat of the timing part: {name: (wall, CPU)} and BToM's r and intervals."""
    out = {}
    for model in MODELS:
        t0, c0 = time.perf_counter(), time.process_time()
        result = run_experiment1(2.5, model=model, data=data)
        out[f"(a) {model}"] = (time.perf_counter() - t0, time.process_time() - c0)
        out[f"(a) {model}: plan"] = (result.timing_s["plan"], result.cpu_s["plan"])
        out[f"(a) {model}: infer"] = (result.timing_s["infer"], result.cpu_s["infer"])
    t0, c0 = time.perf_counter(), time.process_time()
    comparison = compare_with_people(1, people, data, n_boot=args.boot,
                                     motion_heuristic=load_motion_heuristic(1, args.data))
    out["(b) whole comparison"] = (time.perf_counter() - t0, time.process_time() - c0)
    out["(b) of which the models"] = (comparison.timing_s["models"], float("nan"))
    out["(c) statistics alone"] = (comparison.timing_s["compare"], float("nan"))
    figures = tuple((q, st["r"], st["ci"]) for q, st in comparison.stats["btom"].items())
    return {"time": out, "btom": figures}


def timing(args):
    """(a), (b), (c) of the module docstring, ``--repeats`` times; median (min-max) and the ratios
    (b)/(a) and (c)/(a) paired by repeat ((a) BToM is the baseline of the same repeat)."""
    data = load_exp1(args.data)
    people = load_people(1, args.data)
    runs = [_timing_once(args, data, people) for _ in range(args.repeats)]
    same = all(run["btom"] == runs[0]["btom"] for run in runs[1:])
    print(f"\n## What the comparison costs ({args.repeats} repeats, {args.boot} resamples; "
          "median (min-max))\n")
    print("| what | wall (s) | CPU (s) |")
    print("|---|---|---|")
    for name in runs[0]["time"]:
        wall, cpu = (np.array([run["time"][name][k] for run in runs]) for k in (0, 1))
        digits = 3 if wall.max() < 1 else 2
        print(f"| {name} | {spread(wall, digits)} | {'-' if np.isnan(cpu).all() else spread(cpu, digits)} |")

    def wall(name):
        return np.array([run["time"][name][0] for run in runs])

    btom, whole, stats = wall("(a) btom"), wall("(b) whole comparison"), wall("(c) statistics alone")
    all_three = sum(wall(f"(a) {m}") for m in MODELS)
    print(f"\nratios, paired by repeat: (b)/(a BToM) = {spread(whole / btom, 1)}, (b)/(a all three) = "
          f"{spread(whole / all_three, 1)}, (b)/(models at 20 betas) = "
          f"{spread(whole / wall('(b) of which the models'), 3)}, (c)/(a BToM) = {spread(stats / btom, 4)}")
    said = "identical in all" if same else "DIFFERENT between the"
    print(f"BToM against people, Experiment 1 (r, 95% basic-t CI; {said} repeats): "
          + "; ".join(f"{q} {r:.3f} {_fmt(ci)}" for q, r, ci in runs[0]["btom"]))


def _designs(data_dir):
    """(label, experiment, quantity, BToM's predictions at the authors' beta (S, K), real ratings)."""
    exp1, people1 = load_exp1(data_dir), load_people(1, data_dir)
    rows = np.array(analysed_scenarios(people1)) - 1
    for q in ("desire", "belief"):
        m = np.asarray(exp1.reference_predictions("btom", DEFAULT_BETA[1])[q])[rows]
        yield f"Exp. 1 {q}", 1, q, m, _select(people1, q, analysed_scenarios(people1))
    exp2, people2 = load_exp2(data_dir), load_people(2, data_dir)
    m = exp2_in_release_order(exp2.reference_predictions("btom", DEFAULT_BETA[2]), exp2.stimuli)
    yield "Exp. 2 world", 2, "world", m, _select(people2, "world", list(people2.scenarios))


def coverage_part(args):
    from statsmodels.stats.proportion import proportion_confint

    print(f"\n## Coverage of the 95% intervals where the true r is known ({args.datasets} synthetic "
          f"experiments per design, {args.boot} resamples each)\n")
    print("| design | rating model (c, b, sd beta_i, sd u_i, sd v, sd e) | true r | mean r | interval "
          "| coverage (95% CI) | misses below / above | median width |")
    print("|---|---|---|---|---|---|---|---|")
    for label, experiment, quantity, m, ratings in _designs(args.data):
        params = noise_levels(ratings, m)
        out = coverage(m, params, n_subjects=len(ratings), n_scenarios=len(m), n_datasets=args.datasets,
                       n_boot=args.boot, experiment=experiment, quantity=quantity, seed=2027)
        model = ", ".join(f"{v:.2f}" for v in vars(params).values())
        for k, (name, row) in enumerate(out["intervals"].items()):
            lo, hi = proportion_confint(round(row["coverage"] * args.datasets), args.datasets, method="beta")
            head = (f"| {label} ({len(ratings)} x {len(m)}) | {model} | {out['truth']:.3f} "
                    f"| {out['mean_r']:.3f}" if k == 0 else "| | | |")
            print(f"{head} | {name} | {row['coverage']:.3f} ({lo:.3f}-{hi:.3f}) | {row['low']:.3f} / "
                  f"{row['high']:.3f} | {row['width']:.3f} |")
    print(f"\nintervals: {', '.join(f'{k} = {v}' for k, v in INTERVALS.items())}")


def _fmt(interval):
    return "-" if interval is None else f"[{interval[0]:.3f}, {interval[1]:.3f}]"


def held_out(args):
    for experiment, load in ((1, load_exp1), (2, load_exp2)):
        data = load(args.data)
        people = load_people(experiment, args.data)
        heuristic = load_motion_heuristic(experiment, data.directory, data.stimuli)
        comparison = compare_with_people(experiment, people, data, n_boot=args.boot,
                                         motion_heuristic=heuristic)
        print(f"\n## Experiment {experiment}: {len(people.subjects)} subjects, {len(comparison.scenarios)} "
              f"scenarios, reported beta {DEFAULT_BETA[experiment]} (the authors' fit to all these people)\n")
        print("| model | quantity | r at the authors' beta, 95% basic-t CI | boot rank of r | in-sample best "
              "beta (CI), r | held-out subjects: r (range) / authors' beta | held-out scenarios: r / "
              "authors' beta | held-out both: r (range) / authors' beta |")
        print("|---|---|---|---|---|---|---|---|")
        for model, by_q in comparison.stats.items():
            for q, st in by_q.items():
                cv = st["cv"]
                rank = "-" if st["boot_rank"] is None else f"{st['boot_rank']:.2f}"
                best = ("-" if st["best_beta"] is None else
                        f"{st['best_beta']:g} {_fmt(st['best_beta_ci'])}, "
                        f"{st['r_by_beta'][st['best_beta']]:.3f}")
                sub, sc, both = cv["subjects"], cv["scenarios"], cv["both"]
                print(f"| {model} | {q} | {st['r']:.3f} {_fmt(st['ci'])} | {rank} | {best} "
                      f"| {sub['r']:.3f} {_fmt(sub['range'])} / {sub['r_fixed']:.3f} "
                      f"| {sc['r']:.3f} / {sc['r_fixed']:.3f} "
                      f"| {both['r']:.3f} {_fmt(both['range'])} / {both['r_fixed']:.3f} |")
        t = comparison.timing_s
        print(f"(statistics {t['compare']:.2f} s, models {t['models']:.1f} s)")


if __name__ == "__main__":
    main()
