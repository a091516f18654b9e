"""Benchmark BToM Experiment 2 (food carts): speed of planning and inference, and agreement
with the authors' reference predictions.

    python benchmarks/bench_food_carts.py [--repeats 3] [--threads N] [--data DIR]

Prints: the size of the reachable-belief set, planning time (reachable beliefs + exact value
iteration) per model, inference time for all 19 scenarios at beta 1.5, a 20-beta sweep that
reuses the plans, and Pearson r / max |diff| against exp2_reference_predictions.json for
BToM, TrueBelief and NoCost (all 19 scenarios, and the 16 test scenarios alone).

It also reproduces the authors' NoCost *training* run (run_nocost_train.m), whose observer
prior is uniform over all 24 worlds although the training agents rule out closed carts (an
agent whose belief becomes impossible then acts uniformly, as their p_act.m does), to show
that this accounts for the NoCost gap on scenarios 1-3.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np
import torch

from ppl_ige.models.btom import food_carts as fc
from ppl_ige.models.btom.data import load_exp2
from ppl_ige.planning.reachable_beliefs import (
    reachable_belief_planner,
    reachable_belief_value_iteration,
    reachable_beliefs,
)
from ppl_ige.threads import torch_threads


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _matrix(result):
    return np.array([s["arrangements"] for s in result.scenarios])


def _pearson(a, b):
    return float(np.corrcoef(np.ravel(a), np.ravel(b))[0, 1])


def nocost_training_as_the_authors_ran_it(scene, beta):
    """Scenarios 1-3 under NoCost with the observer prior of run_nocost_train.m (uniform over
    all 24 worlds); an agent whose training belief rules out the world it is in acts
    uniformly from the first impossible percept on (their belief vector becomes 0)."""
    plan = reachable_belief_planner(scene.world, dataclasses.replace(scene.task, cost=0.0))
    beliefs, world = plan.beliefs, scene.world
    rows = scene.prior_rows("train").tolist()
    out = []
    for sc in scene.scenarios[:3]:
        log_lik = torch.zeros(len(rows), 24, dtype=torch.float64)
        for ki, k in enumerate(rows):
            for w in range(24):
                b, dead = int(beliefs.initial[k]), False
                for s, a in zip(sc.states, sc.actions):
                    o = int(world.percept[s, w])
                    dead = dead or not bool((beliefs.masks[b] & (world.percept[s] == o)).any())
                    if dead:
                        log_lik[ki, w] += -np.log(6.0)
                    else:
                        b = int(beliefs.successor[b, s, o])
                        log_lik[ki, w] += float(torch.log_softmax(beta * plan.q[b, s], -1)[a])
        post = torch.softmax(log_lik.flatten(), 0).reshape(log_lik.shape).sum(0)
        out.append(fc.arrangement_probs(scene, post).numpy())
    return np.array(out)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--data", default=None)
    args = parser.parse_args(argv)
    threads = torch.get_num_threads() if args.threads is None else args.threads
    with torch_threads(threads):
        run_all(args)


def run_all(args):
    t0 = time.perf_counter()
    data = load_exp2(args.data)
    scene = fc.CartScene.from_data(data)
    print(f"start-up (read stimuli, build the world): {time.perf_counter() - t0:.3f} s")
    print(f"torch threads: {torch.get_num_threads()}")

    pomdp = scene.world.pomdp(scene.task)
    t_bel, beliefs = _median_time(lambda: reachable_beliefs(pomdp, scene.task.priors), args.repeats)
    t_vi, plan = _median_time(lambda: reachable_belief_value_iteration(pomdp, beliefs), args.repeats)
    distinct = len(torch.unique(beliefs.beliefs, dim=0))
    print(f"\n## Planning ({len(scene.task.priors)} priors: 22 test, 10 train, 6 + 6 TrueBelief)")
    print(f"reachable beliefs: {len(beliefs)} ({distinct} distinct vectors); "
          f"enumeration {t_bel * 1e3:.1f} ms")
    print(f"exact value iteration over (belief x 15 states): {plan.iterations} sweeps to residual "
          f"{plan.residual:g}, {t_vi * 1e3:.1f} ms")

    print("\n## Whole of Experiment 2 at beta 1.5 (19 scenarios), median of", args.repeats)
    print("| model | plan (s, cold) | infer 19 scenarios (s) | r all 19x6 | r test 16x6 | max abs diff |")
    print("|---|---|---|---|---|---|")
    results, stores = {}, {model: {} for model in fc.MODELS}       # each model plans cold once
    for model in fc.MODELS:
        store = stores[model]
        cold = fc.run_experiment2(1.5, model, data=data, store=store)
        _, warm = _median_time(lambda: fc.run_experiment2(1.5, model, data=data, store=store), args.repeats)
        mine, ref = _matrix(warm), np.array(data.reference_predictions(model, 1.5))
        results[model] = (mine, ref)
        print(f"| {model} | {cold.timing_s['plan']:.3f} | {warm.timing_s['infer']:.3f} | "
              f"{_pearson(mine, ref):.5f} | {_pearson(mine[3:], ref[3:]):.5f} | "
              f"{np.abs(mine - ref).max():.4f} |")

    mine, ref = results["no-cost"]
    quirk = mine.copy()
    quirk[:3] = nocost_training_as_the_authors_ran_it(scene, 1.5)
    print(f"\nNoCost with the authors' training-run observer prior (24 worlds) on scenarios 1-3: "
          f"r all 19x6 = {_pearson(quirk, ref):.5f}, max abs diff {np.abs(quirk - ref).max():.4f}")

    betas = [0.25 * i for i in range(1, 21)]
    t_sweep, sweep = _median_time(
        lambda: {(m, b): fc.run_experiment2(b, m, data=data, store=stores[m])
                 for m in fc.MODELS for b in betas},
        max(1, args.repeats // 3))                                              # plans in the store
    print(f"\n## Sweep: 3 models x 20 betas x 19 scenarios, plans reused: {t_sweep:.2f} s")
    print("| beta | " + " | ".join(f"r {m}" for m in fc.MODELS) + " |")
    print("|---|---|---|---|")
    for b in betas:
        rs = [_pearson(_matrix(sweep[(m, b)]), data.reference_predictions(m, b)) for m in fc.MODELS]
        print(f"| {b:.2f} | " + " | ".join(f"{r:.4f}" for r in rs) + " |")

    t_on, _ = _median_time(
        lambda: fc.run_experiment2(1.5, "btom", data=data, store=stores["btom"], online=True), args.repeats)
    print(f"\nonline posteriors (after every move), 19 scenarios, BToM: {t_on:.3f} s")


if __name__ == "__main__":
    main()
