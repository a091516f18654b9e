"""Beyond one machine: 2 Dask workers against 1 on this machine, the scheduler's cost per item,
and, from those figures, the wall time of 100,000 recordings on 100 8-core nodes.

    python benchmarks/bench_parallel.py [--reaches 64] [--sweep-models all] [--noop 2000]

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
import os
import tempfile
import time
from pathlib import Path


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


def bench_reaches(n: int, timing: str | None = "free") -> dict:
    """Score ``n`` reaches as ``batch reach`` does: the timed model by default (``timing``), or
    (None) the scene's fixed plans."""
    from ppl_ige.models.batch.recordings import plan_store, scene_description, score_recording
    from ppl_ige.models.reaching.scene import ReachingScene
    from ppl_ige.parallel import Shared

    with tempfile.TemporaryDirectory() as tmp:
        paths = write_reaches(Path(tmp), n)
        description = scene_description("reach", ReachingScene.default())
        plans = Shared(plan_store, description, timing)
        items = [(description, p, plans) for p in paths]
        kwargs = {"timing": timing}
        out = {w: timed_runs(w, score_recording, items, paths, kwargs=kwargs) for w in (0, 1, 2)}
        t0 = time.perf_counter()
        store = plan_store(description, timing)
        out["plan_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        for p in paths:
            score_recording(description, p, store, seed=0, timing=timing)
        out["item_s"] = (time.perf_counter() - t0) / n          # one recording, plans and EKF ready
    return out


def bench_sweep(models: str) -> dict:
    from ppl_ige.models.batch.sweeps import beta_key, food_truck_item, parse_betas, plan_food_trucks_store
    from ppl_ige.models.btom.data import find_data_dir
    from ppl_ige.models.btom.people_comparison import MODELS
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
    out = {w: timed_runs(w, food_truck_item, items, keys, repeats=1, kwargs={"n_boot": 0}) for w in (1, 2)}
    return {**out, "items": len(items)}


def bench_noop(n: int) -> dict:
    keys = [f"noop-{i}" for i in range(n)]
    return {chunk: timed_runs(2, noop, list(range(n)), keys, repeats=2, chunk=chunk) for chunk in (1, 50)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reaches", type=int, default=64)
    parser.add_argument("--sweep-models", default="all", help="models of the beta sweep (default all)")
    parser.add_argument("--noop", type=int, default=2000)
    parser.add_argument("--skip-sweep", action="store_true")
    parser.add_argument("--timing", choices=("free", "fixed", "none"), default="free",
                        help="the reaches' model: batch reach's default timed model (free), its lesion, or "
                             "none (the scene's fixed plans, as before issue 14)")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from ppl_ige.threads import torch_threads

    with torch_threads(1):
        reach = bench_reaches(args.reaches, None if args.timing == "none" else args.timing)
        sweep = None if args.skip_sweep else bench_sweep(args.sweep_models)
        noop_runs = bench_noop(args.noop)
    n = args.reaches
    print(f"(a) {n} reaches: plans {reach['plan_s']:.2f} s; one recording {1e3 * reach['item_s']:.1f} ms "
          "(plans and EKF ready, this process)")
    for w in (0, 1, 2):
        r = reach[w]
        print(f"    workers {w}: cluster start {r['start']:.2f} s; run 1 {r['runs'][0]:.2f} s, "
              f"run 2 {r['runs'][1]:.2f} s")
    print(f"    speed-up 2/1 workers: run 1 {reach[1]['runs'][0] / reach[2]['runs'][0]:.2f}x, "
          f"run 2 {reach[1]['runs'][1] / reach[2]['runs'][1]:.2f}x, with the cluster's start "
          f"{(reach[1]['start'] + reach[1]['runs'][0]) / (reach[2]['start'] + reach[2]['runs'][0]):.2f}x")
    if sweep:
        one, two = sweep[1]["runs"][0], sweep[2]["runs"][0]
        print(f"(b) Experiment 1 sweep, {sweep['items']} items: 1 worker {one:.1f} s, 2 workers {two:.1f} s; "
              f"speed-up {one / two:.2f}x (cluster start {sweep[1]['start']:.1f} / "
              f"{sweep[2]['start']:.1f} s)")
    per_item = {c: min(noop_runs[c]["runs"]) / args.noop for c in noop_runs}
    print(f"(c) scheduler: {1e3 * per_item[1]:.2f} ms an item one per task, "
          f"{1e3 * per_item[50]:.3f} ms an item 50 per task (2 workers, items that do nothing)")
    cores, recordings = 800, 100_000
    compute = recordings * reach["item_s"] / cores
    for chunk in (1, 50):
        overhead = recordings * per_item[chunk]
        print(f"(d) 100,000 recordings on 100 x 8 cores, chunk {chunk}: {compute:.1f} s of items a core "
              f"(at {1e3 * reach['item_s']:.1f} ms each), scheduler {overhead:.1f} s; "
              f"wall about {max(compute, overhead) + reach['plan_s']:.1f} s")


if __name__ == "__main__":
    main()
