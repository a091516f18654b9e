"""Food trucks (Baker et al. 2017, Experiment 1): speed and agreement with the authors' model.

    python benchmarks/bench_food_trucks.py [--data DIR]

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
from ppl_ige.inference import enumerate as enumerate_posterior
from ppl_ige.models.btom import food_trucks as ft
from ppl_ige.models.btom.data import load_exp1


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="BToM data directory")
    args = parser.parse_args()
    data = load_exp1(args.data)
    scene = ft.FoodTruckScene.from_data(data)
    print(f"machine: {platform.processor() or platform.machine()}, torch threads {torch.get_num_threads()}")

    store = {}
    run = ft.run_experiment1(2.5, data=data, store=store)
    print(f"btom, beta 2.5, 78 scenarios: plan {run['timing_s']['plan']:.2f} s, "
          f"infer {run['timing_s']['infer']:.2f} s, total {sum(run['timing_s'].values()):.2f} s wall; "
          f"CPU time plan {run['cpu_s']['plan']:.2f} s, infer {run['cpu_s']['infer']:.2f} s, "
          f"total {sum(run['cpu_s'].values()):.2f} s")
    for model in ft.MODELS:
        out = ft.run_experiment1(2.5, model=model, data=data, store=store)
        r = ft.correlation_with_reference(data, out["results"][2.5], model, 2.5)
        print(f"{model:12s} r(desire) = {r['desire']:.6f}  r(belief) = {r['belief']:.6f}  "
              f"max |diff| desire {r['desire_max_abs_diff']:.1e}, belief {r['belief_max_abs_diff']:.1e}  "
              f"(plan {out['timing_s']['plan']:.2f} s cached or not, infer {out['timing_s']['infer']:.2f} s)")

    betas = data.reference["beta_values"]
    sweep = ft.run_experiment1(betas, data=data, store=store)
    rs = [ft.correlation_with_reference(data, sweep["results"][b], "btom", b) for b in betas]
    print(f"sweep over {len(betas)} betas reusing the plan: infer {sweep['timing_s']['infer']:.2f} s wall, "
          f"{sweep['cpu_s']['infer']:.2f} s CPU "
          f"(plan {sweep['timing_s']['plan']:.3f} s from cache); "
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
