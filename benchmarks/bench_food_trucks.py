"""Food trucks (Baker et al. 2017, Experiment 1): speed and agreement with the authors' model.

    python benchmarks/bench_food_trucks.py [--threads N] [--data DIR]

Prints: planning time (belief-space value iteration, 3 layouts x 343 desires x 28 belief
points x 76 cells, 50 sweeps), inference time for all 78 scenarios at beta 2.5, a sweep over
the reference file's 20 betas reusing the plan, the Pearson r with the authors' predictions
(73 analysed scenarios) for the full model and both lesions, and one scenario by Pyro
enumeration of the observer program against the forward algorithm.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time

import torch

import ppl_ige as ige
from ppl_ige.inference import enumerate_posterior
from ppl_ige.models.btom import food_trucks as ft
from ppl_ige.models.btom.data import load_exp1
from ppl_ige.threads import torch_threads


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="BToM data directory")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    args = parser.parse_args()
    with torch_threads(torch.get_num_threads() if args.threads is None else args.threads):
        run_all(args)


def run_all(args):
    data = load_exp1(args.data)
    scene = ft.FoodTruckScene.from_data(data)
    print(f"machine: {platform.processor() or platform.machine()}, torch threads {torch.get_num_threads()}")

    store = {}
    run = ft.run_experiment1(2.5, data=data, store=store)
    print(f"btom, beta 2.5, 78 scenarios: plan {run.timing_s['plan']:.2f} s, "
          f"infer {run.timing_s['infer']:.2f} s, total {sum(run.timing_s.values()):.2f} s wall; "
          f"CPU time plan {run.cpu_s['plan']:.2f} s, infer {run.cpu_s['infer']:.2f} s, "
          f"total {sum(run.cpu_s.values()):.2f} s")
    for model in ft.MODELS:
        out = ft.run_experiment1(2.5, model=model, data=data, store=store)
        r = out.correlation
        print(f"{model:12s} r(desire) = {r['desire']:.6f}  r(belief) = {r['belief']:.6f}  "
              f"max |diff| desire {r['desire_max_abs_diff']:.1e}, belief {r['belief_max_abs_diff']:.1e}  "
              f"(plan {out.timing_s['plan']:.2f} s cached or not, infer {out.timing_s['infer']:.2f} s)")

    betas = data.reference["beta_values"]
    sweep = ft.run_experiment1(betas, data=data, store=store)
    rs = [res.correlation for res in sweep]
    print(f"sweep over {len(betas)} betas reusing the plan: infer {sweep[0].timing_s['infer']:.2f} s wall, "
          f"{sweep[0].cpu_s['infer']:.2f} s CPU "
          f"(plan {sweep[0].timing_s['plan']:.3f} s from cache); "
          f"min r desire {min(r['desire'] for r in rs):.6f}, min r belief {min(r['belief'] for r in rs):.6f}")

    s1 = ft.stimulus_scenario(scene.body, data.scenario(1))
    with ige.handlers.cache(store=store):
        t0 = time.perf_counter()
        fast = ft.forward_filter(scene, s1, 2.5)
        t1 = time.perf_counter()
        post = enumerate_posterior(ft.observer, scene, s1, 2.5)
        t2 = time.perf_counter()
        short = dataclasses.replace(s1, cells=s1.cells[:6], actions=s1.actions[:5])
        t3 = time.perf_counter()
        ft.forward_filter(scene, short, 2.5)
        t4 = time.perf_counter()
    gap = (post.probs("desire").double() - fast.desire_probs).abs().max()
    print(f"scenario 1 ({len(s1.actions)} moves): forward algorithm {1e3 * (t1 - t0):.1f} ms, "
          f"Pyro enumeration (with the posterior after every move) {t2 - t1:.2f} s; "
          f"max |P(desire) difference| {gap:.1e}; "
          f"5-move prefix by the forward algorithm {1e3 * (t4 - t3):.1f} ms")


if __name__ == "__main__":
    main()
