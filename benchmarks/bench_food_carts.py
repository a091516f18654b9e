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

Every timing is taken ``--repeats`` times, each repeat planning every model cold in a fresh plan
store, and printed beside the tables as median (min-max) over the repeats, wall and process CPU.
Baselines of the same repeat, as paired ratios: the sweep against one inference at beta 1.5 of each
model (summed over the 3 models), the online posteriors against BToM's offline inference. The
posteriors are deterministic: the script says whether every repeat gave the same.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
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


def _timings(fn, repeats):
    """Wall and CPU seconds of ``repeats`` calls of ``fn`` (two lists), and the last call's value."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return (walls, cpus), out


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
    print(f"# bench_food_carts {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {_load()}, "
          f"{args.repeats} repeats")
    t0 = time.perf_counter()
    data = load_exp2(args.data)
    scene = fc.CartScene.from_data(data)
    print(f"start-up (read stimuli, build the world): {time.perf_counter() - t0:.3f} s")
    print(f"torch threads: {torch.get_num_threads()}")

    pomdp = scene.world.pomdp(scene.task)
    t_bel, beliefs = _timings(lambda: reachable_beliefs(pomdp, scene.task.priors), args.repeats)
    t_vi, plan = _timings(lambda: reachable_belief_value_iteration(pomdp, beliefs), args.repeats)
    distinct = len(torch.unique(beliefs.beliefs, dim=0))
    print(f"\n## Planning ({len(scene.task.priors)} priors: 22 test, 10 train, 6 + 6 TrueBelief)")
    print(f"reachable beliefs: {len(beliefs)} ({distinct} distinct vectors); "
          f"enumeration {statistics.median(t_bel[0]) * 1e3:.1f} ms")
    print(f"exact value iteration over (belief x 15 states): {plan.iterations} sweeps to residual "
          f"{plan.residual:g}, {statistics.median(t_vi[0]) * 1e3:.1f} ms")
    runs = [one_repeat(data) for _ in range(args.repeats)]
    first = runs[0]

    print("\n## Whole of Experiment 2 at beta 1.5 (19 scenarios), median of", args.repeats)
    print("| model | plan (s, cold) | infer 19 scenarios (s) | r all 19x6 | r test 16x6 | max abs diff |")
    print("|---|---|---|---|---|---|")
    results = {}
    for model in fc.MODELS:
        mine, ref = first["matrix"][model], np.array(data.reference_predictions(model, 1.5))
        results[model] = (mine, ref)
        plan_s = statistics.median(r["time"][f"{model}: plan, cold"][0] for r in runs)
        infer_s = statistics.median(r["time"][f"{model}: infer 19 scenarios"][0] for r in runs)
        print(f"| {model} | {plan_s:.3f} | {infer_s:.3f} | "
              f"{_pearson(mine, ref):.5f} | {_pearson(mine[3:], ref[3:]):.5f} | "
              f"{np.abs(mine - ref).max():.4f} |")

    mine, ref = results["no-cost"]
    quirk = mine.copy()
    quirk[:3] = nocost_training_as_the_authors_ran_it(scene, 1.5)
    print(f"\nNoCost with the authors' training-run observer prior (24 worlds) on scenarios 1-3: "
          f"r all 19x6 = {_pearson(quirk, ref):.5f}, max abs diff {np.abs(quirk - ref).max():.4f}")

    t_sweep = statistics.median(r["time"][SWEEP][0] for r in runs)
    print(f"\n## Sweep: 3 models x 20 betas x 19 scenarios, plans reused: {t_sweep:.2f} s")
    print("| beta | " + " | ".join(f"r {m}" for m in fc.MODELS) + " |")
    print("|---|---|---|---|")
    for b in BETAS:
        rs = [_pearson(first["sweep"][(m, b)], data.reference_predictions(m, b)) for m in fc.MODELS]
        print(f"| {b:.2f} | " + " | ".join(f"{r:.4f}" for r in rs) + " |")

    t_on = statistics.median(r["time"][ONLINE][0] for r in runs)
    print(f"\nonline posteriors (after every move), 19 scenarios, BToM: {t_on:.3f} s")
    report(runs, {"reachable beliefs": t_bel, "value iteration": t_vi})
    print(f"\nload average at the end: {_load()}")


BETAS = [0.25 * i for i in range(1, 21)]
SWEEP = "sweep: 3 models x 20 betas x 19 scenarios, plans reused"
ONLINE = "online posteriors (after every move), 19 scenarios, BToM"


def one_repeat(data) -> dict:
    """Every Experiment 2 figure once, each model from a fresh plan store: ``{"time": {name: (wall,
    cpu)}, "matrix": {model: (19, 6)}, "sweep": {(model, beta): (19, 6)}}``."""
    stores = {model: {} for model in fc.MODELS}                    # each model plans cold once
    time_s, matrix = {}, {}
    for model in fc.MODELS:
        cold = fc.run_experiment2(1.5, model, data=data, store=stores[model])
        warm = fc.run_experiment2(1.5, model, data=data, store=stores[model])
        time_s[f"{model}: plan, cold"] = (cold.timing_s["plan"], cold.cpu_s["plan"])
        time_s[f"{model}: infer 19 scenarios"] = (warm.timing_s["infer"], warm.cpu_s["infer"])
        matrix[model] = _matrix(warm)
    (w, c), sweep = _timings(lambda: {(m, b): _matrix(fc.run_experiment2(b, m, data=data, store=stores[m]))
                                      for m in fc.MODELS for b in BETAS}, 1)
    time_s[SWEEP] = (w[0], c[0])
    (w, c), _ = _timings(lambda: fc.run_experiment2(1.5, "btom", data=data, store=stores["btom"],
                                                    online=True), 1)
    time_s[ONLINE] = (w[0], c[0])
    return {"time": time_s, "matrix": matrix, "sweep": sweep}


def report(runs, planning):
    """The timings as median (min-max) over the repeats, wall and CPU, and the paired baselines."""
    same = all(np.array_equal(r["matrix"][m], runs[0]["matrix"][m]) for r in runs for m in fc.MODELS) and \
        all(np.array_equal(r["sweep"][k], runs[0]["sweep"][k]) for r in runs for k in runs[0]["sweep"])
    print(f"\nThe posteriors (tables above: the first repeat's) are "
          f"{'identical in all' if same else 'DIFFERENT between the'} {len(runs)} repeats.")
    print(f"\nTimings, median (min-max) over {len(runs)} repeats (each model planned cold in every "
          f"repeat):\n")
    print("| what | wall (s) | CPU (s) |")
    print("|---|---|---|")
    for name, (walls, cpus) in planning.items():
        print(f"| {name} | {_spread(walls, 4)} | {_spread(cpus, 4)} |")
    for name in runs[0]["time"]:
        walls, cpus = zip(*(r["time"][name] for r in runs))
        print(f"| {name} | {_spread(walls)} | {_spread(cpus)} |")

    def ratio(name, base_names, k):
        return [r["time"][name][k] / sum(r["time"][b][k] for b in base_names) for r in runs]

    one = [f"{m}: infer 19 scenarios" for m in fc.MODELS]
    print("\nRatios against the baselines of the same repeat (median (min-max); wall, CPU):\n")
    print(f"- the sweep / one inference at beta 1.5 of each model (sum of the 3; 20 betas): "
          f"{_spread(ratio(SWEEP, one, 0), 1)}, {_spread(ratio(SWEEP, one, 1), 1)}")
    print(f"- online posteriors / the offline inference (BToM, beta 1.5): "
          f"{_spread(ratio(ONLINE, one[:1], 0))}, {_spread(ratio(ONLINE, one[:1], 1))}")


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def _spread(values, digits=3) -> str:
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


if __name__ == "__main__":
    main()
