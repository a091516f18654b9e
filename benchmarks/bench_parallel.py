"""Beyond one machine: 2 Dask workers against 1 on this machine, the scheduler's cost per item,
and, from those figures, the wall time of 100,000 recordings on 100 8-core nodes.

    python benchmarks/bench_parallel.py [--reaches 64] [--sweep-models all] [--noop 2000] [--repeats 3]

Every configuration runs ``--repeats`` rounds (a fresh cluster each, the configurations' order
rotating), and every figure is printed as its median (min-max) over the rounds, the speed-ups
paired by round; workers 0 (this process) is the baseline of the same run.

Measures, in one run:
(a) scoring ``--reaches`` synthetic reaches of the built-in scene (120 frames each, noisy
    rollouts to targets 0..15 in turn; by ``--timing``'s model, default the timed one that
    ``batch reach`` uses) in this process (``--workers 0``), and on an embedded
    LocalCluster of 1 and of 2 workers: the cluster's start, and the run (the shared plans,
    their transfer, every worker's first-use imports, the items), twice on the same cluster;
(b) the Experiment 1 beta sweep (``ppl-ige sweep food-trucks --experiment 1 --beta
    0.5:10:0.5``, every model) on 1 and 2 workers;
(c) the scheduler's cost per item: ``--noop`` items that do nothing, on 2 workers, one item
    per task and 50 per task.
Prints the speed-ups 2 workers / 1 worker (ideal 2) and the estimate.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def noop(x, *, seed):
    """An item that does nothing (the scheduler's cost alone)."""
    return x


def write_reaches(folder: Path, n: int) -> list[str]:
    """``n`` noisy reaches of the built-in scene as CSV recordings; their paths."""
    import ppl_ige as ige
    from ppl_ige.goals import plan_all_goals, synthetic_observations
    from ppl_ige.models.reaching.scene import ReachingScene

    scene = ReachingScene.default()
    paths = []
    with ige.handlers.cache():
        plans = plan_all_goals(scene)
        for i in range(n):
            y = synthetic_observations(scene, i % scene.n_goals, seed=1000 + i, plans=plans)
            path = folder / f"reach_{i:03d}.csv"
            with open(path, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(("x", "y", "z"))
                w.writerows(y.tolist())
            paths.append(str(path))
    return paths


def timed_runs(workers: int, work, items, keys, repeats: int = 2, kwargs=None, chunk: int = 1) -> dict:
    """Start a cluster of ``workers`` (0: none), run the items ``repeats`` times; the times."""
    from contextlib import nullcontext

    from ppl_ige.parallel import connect, map_items

    t0 = time.perf_counter()
    with (connect(workers=workers) if workers else nullcontext(None)) as client:
        start = time.perf_counter() - t0
        runs = []
        for _ in range(repeats):
            t1 = time.perf_counter()
            out = map_items(work, items, keys=keys, client=client, kwargs=kwargs, progress=False, chunk=chunk)
            runs.append(time.perf_counter() - t1)
            failed = [r for r in out if not r.ok]
            if failed:
                raise RuntimeError(f"{len(failed)} items failed, e.g. {failed[0].error}")
    return {"start": start, "runs": runs}


def rounds(n: int, configs, measure) -> dict:
    """``measure(config)`` for every config, ``n`` rounds, the configs' order rotating each round
    (so no config always runs first after another's teardown); {config: [result per round]}."""
    out = {c: [] for c in configs}
    for r in range(n):
        order = list(configs)[r % len(configs):] + list(configs)[: r % len(configs)]
        for c in order:
            out[c].append(measure(c))
    return out


def spread(values) -> str:
    """``median (min-max)`` of ``values``."""
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):.2f} ({v.min():.2f}-{v.max():.2f})"


def bench_reaches(n: int, timing: str | None, repeats: int) -> dict:
    """Score ``n`` reaches as ``batch reach`` does: the timed model by default (``timing``), or
    (None) the scene's fixed plans; ``repeats`` rounds of 0, 1 and 2 workers."""
    from ppl_ige.models.batch.recordings import plan_store, scene_description, score_recording
    from ppl_ige.models.reaching.scene import ReachingScene
    from ppl_ige.parallel import Shared

    with tempfile.TemporaryDirectory() as tmp:
        paths = write_reaches(Path(tmp), n)
        description = scene_description("reach", ReachingScene.default())
        plans = Shared(plan_store, description, timing)
        items = [(description, p, plans) for p in paths]
        kwargs = {"timing": timing}
        out = rounds(repeats, (0, 1, 2),
                     lambda w: timed_runs(w, score_recording, items, paths, kwargs=kwargs))
        t0 = time.perf_counter()
        store = plan_store(description, timing)
        out["plan_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        for p in paths:
            score_recording(description, p, store, seed=0, timing=timing)
        out["item_s"] = (time.perf_counter() - t0) / n          # one recording, plans and EKF ready
    return out


def bench_sweep(models: str, repeats: int) -> dict:
    from ppl_ige.models.batch.sweeps import beta_key, food_truck_item, parse_betas, plan_food_trucks_store
    from ppl_ige.models.btom.data import find_data_dir
    from ppl_ige.models.btom.people.comparison import MODELS
    from ppl_ige.parallel import Shared

    data_dir = str(find_data_dir(None))
    chosen = list(MODELS) if models == "all" else models.split(",")
    betas = parse_betas("0.5:10:0.5")
    items, keys = [], []
    for m in chosen:
        plans = Shared(plan_food_trucks_store, 1, m, data_dir)
        for b in betas:
            items.append((1, m, b, data_dir, plans))
            keys.append(f"{m}@{beta_key(b)}")
    out = rounds(repeats, (1, 2), lambda w: timed_runs(w, food_truck_item, items, keys, repeats=1,
                                                       kwargs={"n_boot": 0}))
    return {**out, "items": len(items), "models": chosen}


def bench_noop(n: int, repeats: int) -> dict:
    keys = [f"noop-{i}" for i in range(n)]
    return {chunk: timed_runs(2, noop, list(range(n)), keys, repeats=repeats, chunk=chunk)
            for chunk in (1, 50)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reaches", type=int, default=64)
    parser.add_argument("--sweep-models", default="all", help="models of the beta sweep (default all)")
    parser.add_argument("--noop", type=int, default=2000)
    parser.add_argument("--skip-sweep", action="store_true")
    parser.add_argument("--repeats", type=int, default=3,
                        help="rounds of every configuration (each a fresh cluster; at least 3)")
    parser.add_argument("--timing", choices=("free", "fixed", "none"), default="free",
                        help="the reaches' model: batch reach's default timed model (free), its lesion, or "
                             "none (the scene's fixed plans, as before issue 14)")
    args = parser.parse_args()
    if args.repeats < 3:
        parser.error("--repeats must be at least 3")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from ppl_ige.threads import torch_threads

    print(f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}, {args.repeats} rounds")
    with torch_threads(1):
        reach = bench_reaches(args.reaches, None if args.timing == "none" else args.timing, args.repeats)
        sweep = None if args.skip_sweep else bench_sweep(args.sweep_models, args.repeats)
        noop_runs = bench_noop(args.noop, args.repeats)
    report(args, reach, sweep, noop_runs)
    print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


def report(args, reach, sweep, noop_runs) -> None:
    """Print medians (min-max) over the rounds, and the speed-ups paired by round."""
    n = args.reaches
    print(f"(a) {n} reaches: plans {reach['plan_s']:.2f} s; one recording {1e3 * reach['item_s']:.1f} ms "
          "(plans and EKF ready, this process); median (min-max) over the rounds:")
    for w in (0, 1, 2):
        r = reach[w]
        print(f"    workers {w}: cluster start {spread([x['start'] for x in r])} s; run 1 "
              f"{spread([x['runs'][0] for x in r])} s, run 2 {spread([x['runs'][1] for x in r])} s")
    for label, k in (("run 1 (cold)", 0), ("run 2 (warm)", 1)):
        ratio = [a["runs"][k] / b["runs"][k] for a, b in zip(reach[1], reach[2])]
        print(f"    speed-up 2/1 workers, {label}, paired by round: {spread(ratio)}")
    whole = [(a["start"] + a["runs"][0]) / (b["start"] + b["runs"][0]) for a, b in zip(reach[1], reach[2])]
    print(f"    speed-up 2/1 workers with the cluster's start: {spread(whole)}")
    if sweep:
        one, two = [x["runs"][0] for x in sweep[1]], [x["runs"][0] for x in sweep[2]]
        print(f"(b) Experiment 1 sweep ({', '.join(sweep['models'])}), {sweep['items']} items: 1 worker "
              f"{spread(one)} s, 2 workers {spread(two)} s; speed-up paired by round "
              f"{spread([a / b for a, b in zip(one, two)])} (cluster start "
              f"{spread([x['start'] for x in sweep[1]])} / {spread([x['start'] for x in sweep[2]])} s)")
    per_item = {c: np.array(noop_runs[c]["runs"]) / args.noop for c in noop_runs}
    print(f"(c) scheduler, 2 workers, items that do nothing: {spread(1e3 * per_item[1])} ms an item one per "
          f"task, {spread(1e3 * per_item[50])} ms an item 50 per task ({args.repeats} runs)")
    cores, recordings = 800, 100_000
    compute = recordings * reach["item_s"] / cores
    for chunk in (1, 50):
        overhead = recordings * float(np.median(per_item[chunk]))
        print(f"(d) 100,000 recordings on 100 x 8 cores, chunk {chunk}: {compute:.1f} s of items a core "
              f"(at {1e3 * reach['item_s']:.1f} ms each), scheduler {overhead:.1f} s; "
              f"wall about {max(compute, overhead) + reach['plan_s']:.1f} s")


if __name__ == "__main__":
    main()
