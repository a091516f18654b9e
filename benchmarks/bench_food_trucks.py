"""Food trucks (Baker et al. 2017, Experiment 1): speed and agreement with the authors' model.

    python benchmarks/bench_food_trucks.py [--threads N] [--data DIR] [--repeats 3]

Prints: planning time (belief-space value iteration, 3 layouts x 343 desires x 28 belief
points x 76 cells, 50 sweeps), inference time for all 78 scenarios at beta 2.5, a sweep over
the reference file's 20 betas reusing the plan, the Pearson r with the authors' predictions
(73 analysed scenarios) for the full model and both lesions, and one scenario by Pyro
enumeration of the observer program against the forward algorithm.

Every timing is taken ``--repeats`` times (at least 3), each repeat with a fresh plan store (so it
plans from cold), and printed as median (min-max) over the repeats, wall and process CPU seconds.
Baselines of the same repeat, as paired ratios: the sweep's 20 betas against one inference at beta
2.5 (the plan reused by both: 20 is the cost of 20 independent inferences), and Pyro enumeration
against the forward algorithm on scenario 1. The r are seeded-free and deterministic: the script
checks whether every repeat gives the same, and says so.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import time

import numpy as np
import torch

import ppl_ige as ige
from ppl_ige.inference import enumerate_posterior
from ppl_ige.models.btom import food_trucks as ft
from ppl_ige.models.btom.data import load_exp1
from ppl_ige.threads import torch_threads


def spread(values, digits=2) -> str:
    """``median (min-max)`` of ``values``."""
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


def load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="BToM data directory")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of every timing (at least 3)")
    args = parser.parse_args()
    if args.repeats < 3:
        parser.error("--repeats must be at least 3")
    with torch_threads(torch.get_num_threads() if args.threads is None else args.threads):
        print(f"# bench_food_trucks {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
              f"load average {load()}; machine: {platform.processor() or platform.machine()}, "
              f"torch threads {torch.get_num_threads()}, {args.repeats} repeats")
        data = load_exp1(args.data)
        runs = [one_repeat(data) for _ in range(args.repeats)]
        report(runs)
        print(f"\nload average at the end: {load()}")


def one_repeat(data) -> dict:
    """Every figure once, from a fresh plan store: ``{"time": {name: (wall, cpu)}, "acc": {...}}``."""
    scene = ft.FoodTruckScene.from_data(data)
    store, time_s, acc = {}, {}, {}
    run = ft.run_experiment1(2.5, data=data, store=store)
    for part in ("plan", "infer"):
        time_s[f"btom, beta 2.5: {part}"] = (run.timing_s[part], run.cpu_s[part])
    time_s["btom, beta 2.5: plan + infer"] = (sum(run.timing_s.values()), sum(run.cpu_s.values()))
    for model in ft.MODELS:
        out = ft.run_experiment1(2.5, model=model, data=data, store=store)
        acc[model] = tuple(out.correlation[k] for k in ("desire", "belief", "desire_max_abs_diff",
                                                        "belief_max_abs_diff"))
        time_s[f"{model}: plan (from the store where shared)"] = (out.timing_s["plan"], out.cpu_s["plan"])
        time_s[f"{model}: infer, 78 scenarios, beta 2.5"] = (out.timing_s["infer"], out.cpu_s["infer"])
    betas = data.reference["beta_values"]
    sweep = ft.run_experiment1(betas, data=data, store=store)
    time_s[f"btom: sweep of {len(betas)} betas, infer (plan from the store)"] = (
        sweep[0].timing_s["infer"], sweep[0].cpu_s["infer"])
    acc["sweep min r"] = (min(r.correlation["desire"] for r in sweep),
                          min(r.correlation["belief"] for r in sweep))

    s1 = ft.stimulus_scenario(scene.body, data.scenario(1))
    with ige.handlers.cache(store=store):
        (fast, t_fwd), (post, t_enum) = (_timed(ft.forward_filter, scene, s1, 2.5),
                                         _timed(enumerate_posterior, ft.observer, scene, s1, 2.5))
        short = dataclasses.replace(s1, cells=s1.cells[:6], actions=s1.actions[:5])
        _, t_short = _timed(ft.forward_filter, scene, short, 2.5)
    time_s[f"scenario 1 ({len(s1.actions)} moves), forward algorithm"] = t_fwd
    time_s["scenario 1, Pyro enumeration (the posterior after every move)"] = t_enum
    time_s["scenario 1, 5-move prefix, forward algorithm"] = t_short
    acc["scenario 1 max |P(desire) difference|"] = (
        float((post.probs("desire").double() - fast.desire_probs).abs().max()),)
    return {"time": time_s, "acc": acc}


def _timed(fn, *args):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, (time.perf_counter() - t0, time.process_time() - c0)


def report(runs):
    acc = runs[0]["acc"]
    same = all(run["acc"] == acc for run in runs[1:])
    print(f"\nAgreement with the authors' predictions, beta 2.5, 73 analysed scenarios (first repeat; "
          f"{'identical in all' if same else 'DIFFERENT between the'} {len(runs)} repeats):\n")
    if not same:
        print(*(run["acc"] for run in runs), sep="\n")
    for model in ft.MODELS:
        r = acc[model]
        print(f"{model:12s} r(desire) = {r[0]:.6f}  r(belief) = {r[1]:.6f}  "
              f"max |diff| desire {r[2]:.1e}, belief {r[3]:.1e}")
    print(f"sweep: min r desire {acc['sweep min r'][0]:.6f}, min r belief {acc['sweep min r'][1]:.6f}")
    print(f"scenario 1, enumeration against the forward algorithm: max |P(desire) difference| "
          f"{acc['scenario 1 max |P(desire) difference|'][0]:.1e}")

    print(f"\nTimings, median (min-max) over {len(runs)} repeats:\n")
    print("| what | wall (s) | CPU (s) |")
    print("|---|---|---|")
    for name in runs[0]["time"]:
        walls, cpus = zip(*(run["time"][name] for run in runs))
        digits = 4 if max(walls) < 0.1 else 2
        print(f"| {name} | {spread(walls, digits)} | {spread(cpus, digits)} |")

    def wall(name):
        return np.array([run["time"][name][0] for run in runs])

    one = wall("btom: infer, 78 scenarios, beta 2.5")
    sweep = wall(next(k for k in runs[0]["time"] if k.startswith("btom: sweep")))
    fwd = wall(next(k for k in runs[0]["time"] if k.endswith("moves), forward algorithm")))
    enum = wall("scenario 1, Pyro enumeration (the posterior after every move)")
    print("\nRatios against the baselines of the same repeat (median (min-max)):\n")
    print(f"- the 20-beta sweep / one inference at beta 2.5 (both reuse the plan): {spread(sweep / one)}")
    print(f"- Pyro enumeration / the forward algorithm, scenario 1: {spread(enum / fwd, 1)}")


if __name__ == "__main__":
    main()
