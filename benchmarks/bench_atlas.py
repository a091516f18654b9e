"""Continuous goals at sensor speed: the plan atlas's accuracy and the 2,000-particle SMC's speed.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_atlas.py [--reaches 20] [--particles 2000]

Measures, in one run, on the built-in reaching scene (targets anywhere on the table rectangle):
(1) the one-off build of a :class:`~ppl_ige.planning.plan_atlas.PlanAtlas` (iLQG on a grid of
    targets, its accuracy check at the cell centres) and of its filter tables; save and load;
(2) interpolated against fully planned plans at random table points: the final hand error,
    the largest distance between the two hand paths, and the EKF log-likelihood of a synthetic
    reach under each (the same reach); the cost of one target's interpolated plan;
(3) ``ContinuousGoalSMC`` with ``--particles`` on ``--reaches`` synthetic reaches to uniform table
    points (as benchmarks/results_inference.md section 2): frames filtered per second (moves
    included; 30 = a 30 Hz tracker), per-frame latency (median, 99th percentile), the
    posterior-mean error at 25/50/75/100% of the reach, and the same error of the exact
    posterior of the atlas model by quadrature on a 57 x 73 grid (what no sampler can beat).
"""

from __future__ import annotations

import argparse
import datetime
import time

import numpy as np
from tqdm import tqdm

import ppl_ige as ige
from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.goals.atlas_filter import AtlasTables, ContinuousGoalSMC, atlas_log_likelihoods
from ppl_ige.models.reaching.continuous import PlanBank, synthetic_reach_to, table_rectangle
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.planning import planner_for
from ppl_ige.planning.plan_atlas import PlanAtlas
from ppl_ige.planning.tasks import ReachTask
from ppl_ige.threads import torch_threads

PCTS = (25, 50, 75, 100)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reaches", type=int, default=20)
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--points", type=int, default=20, help="random points of part (2)")
    args = ap.parse_args()
    print(f"# bench_atlas {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M:%S} UTC")
    scene = ReachingScene.default()
    lo, hi, h = (v.numpy() if hasattr(v, "numpy") else v for v in table_rectangle(scene))
    with torch_threads(1):
        t0 = time.perf_counter()
        atlas = PlanAtlas.build(scene.body, lo, hi, h)
        build = time.perf_counter() - t0
        t0 = time.perf_counter()
        tables = AtlasTables(atlas, scene.sensor, scene.motion_noise, scene.frames)
        tables.rows(np.ones(0, bool))
        t_tables = time.perf_counter() - t0
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            path = atlas.save(f"{d}/atlas")
            t_save = time.perf_counter() - t0
            t0 = time.perf_counter()
            PlanAtlas.load(path, key=atlas.key)
            t_load = time.perf_counter() - t0
            size = path.stat().st_size
        c = atlas.check
        print(
            f"\n## 1. Build\n\natlas {atlas.shape[0]} x {atlas.shape[1]} nodes, spacing "
            f"{np.round(atlas.spacing * 100, 2).tolist()} cm, built in {build:.2f} s (refinements "
            f"{c['refinements']}); cell-centre check ({c['centres']} centres, tolerance "
            f"{c['tolerance'] * 1000:.0f} mm): "
            f"final error max {c['final_error_max'] * 1000:.2f} mm (mean "
            f"{c['final_error_mean'] * 1000:.2f}), "
            f"path error max {c['path_error_max'] * 1000:.2f} mm; filter tables {t_tables:.2f} s; "
            f"save {t_save:.2f} s, load {t_load:.3f} s, {size / 1e6:.1f} MB"
        )

        rng = np.random.default_rng(7)
        xy = rng.uniform(lo, hi, (args.points, 2))
        full = planner_for(scene.body)(scene.body, ReachTask("hand", atlas.points(xy)))
        interp = atlas.plan(xy)
        hand = lambda X: scene.body.site_positions(X.reshape(-1, scene.body.nx), "hand")[:, 0].reshape(  # noqa: E731
            len(xy), -1, 3
        )
        final = np.linalg.norm(hand(interp.states)[:, -1] - atlas.points(xy), axis=-1)
        path_err = np.linalg.norm(hand(interp.states) - hand(np.asarray(full.states)), axis=-1).max(1)
        bank = PlanBank(scene.body)
        dll = []
        for i in range(len(xy)):
            y = synthetic_reach_to(scene, xy[i], seed=100 + i, bank=bank)
            exact = float(TrajectoryLikelihood(full[i], scene.sensor, scene.motion_noise).log_prob(y))
            dll.append(float(atlas_log_likelihoods(tables, y, xy[i : i + 1]).sum()) - exact)
        reps = 200
        t0 = time.perf_counter()
        for i in range(reps):
            atlas.plan(xy[i % len(xy)][None])
        per_plan = (time.perf_counter() - t0) / reps
        print(
            f"\n## 2. Interpolated against fully planned ({len(xy)} random table points)\n\n"
            f"final hand error: mean {final.mean() * 1000:.2f} mm, max {final.max() * 1000:.2f} mm; "
            f"hand path "
            f"distance to the full plan's: mean {path_err.mean() * 1000:.2f} mm, max "
            f"{path_err.max() * 1000:.2f} mm; "
            f"EKF log-likelihood of a reach, atlas minus full plan: mean {np.mean(dll):+.2f}, mean |.| "
            f"{np.mean(np.abs(dll)):.2f}, max |.| {np.max(np.abs(dll)):.2f} nats (a reach scores "
            f"~{exact:.0f}); one "
            f"target's whole interpolated plan {per_plan * 1e3:.2f} ms; per frame a particle needs only its "
            f"blended filter row (part 3)"
        )

        gx, gy = np.linspace(lo[0], hi[0], 57), np.linspace(lo[1], hi[1], 73)
        grid = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
        errs = {p: [] for p in PCTS}
        quad = {p: [] for p in PCTS}
        fps, lat, resamplings, acc = [], [], [], []
        points = rng.uniform(lo, hi, (args.reaches, 2))
        for r in tqdm(range(args.reaches), desc="reaches"):
            y = synthetic_reach_to(scene, points[r], seed=r, bank=bank)
            smc = ContinuousGoalSMC(tables, particles=args.particles, seed=r)
            t0 = time.perf_counter()
            out = smc.run(y)
            fps.append(len(y) / (time.perf_counter() - t0))
            lat += [o["seconds"] for o in out]
            resamplings.append(smc.resamplings)
            acc.append(smc.accepted / max(smc.proposed, 1))
            ll = atlas_log_likelihoods(tables, y, grid).cumsum(1)
            for p in PCTS:
                k = int(round(p / 100 * (len(y) - 1)))
                errs[p].append(np.linalg.norm(out[k]["mean"] - points[r]) * 100)
                w = np.exp(ll[:, k] - ll[:, k].max())
                quad[p].append(np.linalg.norm(w @ grid / w.sum() - points[r]) * 100)
        lat = np.asarray(lat) * 1e3
        print(f"\n## 3. SMC, {args.particles} particles, {args.reaches} reaches of {len(y)} frames\n")
        print(
            f"frames per second (moves included): mean {np.mean(fps):.1f}, min {np.min(fps):.1f} "
            f"(real time for a 30 Hz tracker: {np.mean(fps) / 30:.2f}x mean, {np.min(fps) / 30:.2f}x worst "
            f"reach); "
            f"per-frame latency median {np.median(lat):.1f} ms, 99th percentile "
            f"{np.percentile(lat, 99):.1f} ms, "
            f"max {lat.max():.0f} ms; resamplings per reach {np.mean(resamplings):.1f}, MH acceptance "
            f"{np.mean(acc):.2f}\n"
        )
        print("| posterior-mean error (cm, mean / median) | " + " | ".join(f"{p}%" for p in PCTS) + " |")
        print("|---|" + "---|" * len(PCTS))
        print(
            "| SMC | " + " | ".join(f"{np.mean(errs[p]):.2f} / {np.median(errs[p]):.2f}" for p in PCTS) + " |"
        )
        print(
            "| exact posterior of the atlas model (quadrature) | "
            + " | ".join(f"{np.mean(quad[p]):.2f} / {np.median(quad[p]):.2f}" for p in PCTS)
            + " |"
        )
        print(
            "| today (results_inference.md, SMC 64 particles) | 6.53 / 5.83 | 3.10 / 2.98 | 1.37 / 1.52 | "
            "0.47 / 0.45 |"
        )


if __name__ == "__main__":
    with ige.handlers.cache():
        main()
