"""The models held against people (Baker et al. 2017, Experiment 1): what the comparison costs
beside planning and inferring the experiment once.

    python benchmarks/bench_people.py [--threads 1] [--data DIR] [--boot 1000]

Measures, in one run: (a) planning and inferring Experiment 1 once (78 scenarios, beta 2.5),
for BToM and for each of the three models; (b) the whole comparison of ``ppl-ige food-trucks
--compare-people``: three models, the authors' 20 betas, ``--boot`` bootstrap resamples of the
16 subjects; (c) the statistics alone (correlations, bootstraps and best betas, given the
models' predictions). Prints the ratios (b)/(a) and (c)/(a), and the correlations.
"""

from __future__ import annotations

import argparse
import platform
import time

import torch

from ppl_ige.models.btom.data import load_exp1, load_motion_heuristic, load_people
from ppl_ige.models.btom.people_comparison import MODELS, compare_with_people
from ppl_ige.models.btom.trucks_experiment import run_experiment1
from ppl_ige.threads import torch_threads


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="BToM data directory (default: as ppl-ige finds it)")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1)")
    parser.add_argument("--boot", type=int, default=1000, help="bootstrap resamples (default 1000)")
    args = parser.parse_args()
    with torch_threads(args.threads):
        run(args)


def run(args):
    data = load_exp1(args.data)
    people = load_people(1, args.data)
    print(f"machine: {platform.processor() or platform.machine()}, torch threads {torch.get_num_threads()}")
    once = {}
    for model in MODELS:
        t0 = time.perf_counter()
        result = run_experiment1(2.5, model=model, data=data)
        once[model] = time.perf_counter() - t0
        print(f"(a) {model:12s} plan + infer once: {once[model]:6.2f} s  "
              f"(plan {result.timing_s['plan']:.2f} s, infer {result.timing_s['infer']:.2f} s)")
    t0 = time.perf_counter()
    comparison = compare_with_people(1, people, data, n_boot=args.boot,
                                     motion_heuristic=load_motion_heuristic(1, args.data))
    whole = time.perf_counter() - t0
    stats_only = comparison.timing_s["compare"]
    all_once = sum(once.values())
    print(f"(b) whole comparison, 3 models x 20 betas x {args.boot} resamples: {whole:.1f} s "
          f"(models {comparison.timing_s['models']:.1f} s)")
    print(f"(c) statistics alone: {stats_only:.3f} s")
    print(f"ratios: (b)/(a BToM) = {whole / once['btom']:.1f}, (b)/(a all three) = {whole / all_once:.1f}, "
          f"(c)/(a BToM) = {stats_only / once['btom']:.4f}")
    for model, row in comparison.stats.items():
        print(f"  {model:17s}" + "".join(
            f"  {q}: r = {s['r']:.3f} [{s['ci'][0]:.3f}, {s['ci'][1]:.3f}]"
            + ("" if s["best_beta"] is None else f", best beta {s['best_beta']:g} "
               f"[{s['best_beta_ci'][0]:g}, {s['best_beta_ci'][1]:g}]") for q, s in row.items()))


if __name__ == "__main__":
    main()
