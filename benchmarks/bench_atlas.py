"""Continuous goals at sensor speed: the plan atlas's accuracy and the 2,000-particle SMC's speed.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_atlas.py [--reaches 20] [--particles 2000] [--repeats 3]

Measures, on the built-in reaching scene (targets anywhere on the table rectangle):
(1) the one-off build of a :class:`~ppl_ige.planning.plan_atlas.PlanAtlas` (iLQG on a grid of
    targets, its accuracy check at the cell centres) and of its filter tables; save and load;
(2) interpolated against fully planned plans at random table points: the final hand error,
    the largest distance between the two hand paths, and the EKF log-likelihood of a synthetic
    reach under each (the same reach); the cost of one target's interpolated plan, beside one
    target's share of iLQG planning the same points (the baseline);
(3) ``ContinuousGoalSMC`` with ``--particles`` on ``--reaches`` synthetic reaches to uniform table
    points (as benchmarks/results_inference.md section 2): frames filtered per second (moves
    included; 30 = a 30 Hz tracker), per-frame latency (median, 99th percentile), the
    posterior-mean error at 25/50/75/100% of the reach, and the same error of the exact
    posterior of the atlas model by quadrature on a 57 x 73 grid (what no sampler can beat),
    whose time over the whole reach is the baseline of the SMC's.

Everything is done ``--repeats`` times (at least 3; a fresh atlas each time): every timing is
printed as median (min-max) over the repeats (a latency percentile: over all frames of all
repeats, with the range of the repeats' own), wall and process CPU seconds, and ratios to the
baselines paired by repeat. The accuracy figures are deterministic (seeded): the script says
whether every repeat gave the same and prints the first's.
"""

from __future__ import annotations

import argparse
import datetime
import os
import tempfile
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


class Clock:
    """Wall and process CPU seconds of a ``with`` block: ``.wall``, ``.cpu``."""

    def __enter__(self):
        self.t0, self.c0 = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall, self.cpu = time.perf_counter() - self.t0, time.process_time() - self.c0


def spread(values, digits=2) -> str:
    """``median (min-max)`` of ``values``."""
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


def build_part(scene, lo, hi, h):
    """(1): the atlas, its tables, ``{"time": {name: (wall, cpu)}, "acc": {...}}``."""
    out = {"time": {}, "acc": {}}
    with Clock() as c:
        atlas = PlanAtlas.build(scene.body, lo, hi, h)
    out["time"]["atlas build (iLQG grid + cell-centre check)"] = (c.wall, c.cpu)
    with Clock() as c:
        tables = AtlasTables(atlas, scene.sensor, scene.motion_noise, scene.frames)
        tables.rows(np.ones(0, bool))
    out["time"]["filter tables"] = (c.wall, c.cpu)
    with tempfile.TemporaryDirectory() as d:
        with Clock() as c:
            path = atlas.save(f"{d}/atlas")
        out["time"]["save"] = (c.wall, c.cpu)
        with Clock() as c:
            PlanAtlas.load(path, key=atlas.key)
        out["time"]["load"] = (c.wall, c.cpu)
        size = path.stat().st_size
    ch = atlas.check
    out["acc"]["build"] = (
        f"atlas {atlas.shape[0]} x {atlas.shape[1]} nodes, spacing "
        f"{np.round(atlas.spacing * 100, 2).tolist()} cm (refinements {ch['refinements']}); "
        f"cell-centre check ({ch['centres']} centres, tolerance "
        f"{ch['tolerance'] * 1000:.0f} mm): final error max {ch['final_error_max'] * 1000:.2f} mm (mean "
        f"{ch['final_error_mean'] * 1000:.2f}), path error max {ch['path_error_max'] * 1000:.2f} mm; "
        f"{size / 1e6:.1f} MB on disk")
    return atlas, tables, out


def interpolation_part(scene, atlas, tables, xy, bank, reps=200):
    """(2) at the points ``xy`` (P, 2): accuracy against iLQG, and the time of a plan each way."""
    out = {"time": {}, "acc": {}}
    with Clock() as c:
        full = planner_for(scene.body)(scene.body, ReachTask("hand", atlas.points(xy)))
    out["time"][f"iLQG, the {len(xy)} points planned together, per target (baseline)"] = (
        c.wall / len(xy), c.cpu / len(xy))
    interp = atlas.plan(xy)

    def hand(states):
        return scene.body.site_positions(states.reshape(-1, scene.body.nx), "hand")[:, 0].reshape(
            len(xy), -1, 3)

    final = np.linalg.norm(hand(interp.states)[:, -1] - atlas.points(xy), axis=-1)
    path_err = np.linalg.norm(hand(interp.states) - hand(np.asarray(full.states)), axis=-1).max(1)
    dll = []
    for i in range(len(xy)):
        y = synthetic_reach_to(scene, xy[i], seed=100 + i, bank=bank)
        exact = float(TrajectoryLikelihood(full[i], scene.sensor, scene.motion_noise).log_prob(y))
        dll.append(float(atlas_log_likelihoods(tables, y, xy[i: i + 1]).sum()) - exact)
    with Clock() as c:
        for i in range(reps):
            atlas.plan(xy[i % len(xy)][None])
    out["time"]["one target's whole interpolated plan"] = (c.wall / reps, c.cpu / reps)
    out["acc"]["interpolation"] = (
        f"final hand error: mean {final.mean() * 1000:.2f} mm, max {final.max() * 1000:.2f} mm; hand path "
        f"distance to the full plan's: mean {path_err.mean() * 1000:.2f} mm, max {path_err.max() * 1000:.2f} "
        f"mm; EKF log-likelihood of a reach, atlas minus full plan: mean {np.mean(dll):+.2f}, mean |.| "
        f"{np.mean(np.abs(dll)):.2f}, max |.| {np.max(np.abs(dll)):.2f} nats (a reach scores ~{exact:.0f})")
    return out


def smc_part(scene, tables, points, bank, particles):
    """(3) on reaches to ``points``: per reach the SMC's wall/CPU, its per-frame latencies, the
    quadrature's wall/CPU, and the errors of both."""
    lo, hi, _ = (v.numpy() if hasattr(v, "numpy") else v for v in table_rectangle(scene))
    gx, gy = np.linspace(lo[0], hi[0], 57), np.linspace(lo[1], hi[1], 73)
    grid = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
    res = {k: [] for k in ("wall", "cpu", "fps", "lat", "qwall", "qcpu", "err", "quad", "resample", "acc")}
    for r in tqdm(range(len(points)), desc="reaches"):
        y = synthetic_reach_to(scene, points[r], seed=r, bank=bank)
        smc = ContinuousGoalSMC(tables, particles=particles, seed=r)
        with Clock() as c:
            out = smc.run(y)
        res["wall"].append(c.wall)
        res["cpu"].append(c.cpu)
        res["fps"].append(len(y) / c.wall)
        res["lat"] += [o["seconds"] for o in out]
        res["resample"].append(smc.resamplings)
        res["acc"].append(smc.accepted / max(smc.proposed, 1))
        with Clock() as c:
            ll = atlas_log_likelihoods(tables, y, grid).cumsum(1)
        res["qwall"].append(c.wall)
        res["qcpu"].append(c.cpu)
        ks = [int(round(p / 100 * (len(y) - 1))) for p in PCTS]
        res["err"].append([np.linalg.norm(out[k]["mean"] - points[r]) * 100 for k in ks])
        w = [np.exp(ll[:, k] - ll[:, k].max()) for k in ks]
        res["quad"].append([np.linalg.norm(wk @ grid / wk.sum() - points[r]) * 100 for wk in w])
    res["frames"] = len(y)
    return {k: np.asarray(v) if isinstance(v, list) else v for k, v in res.items()}


def report(args, parts, smcs):
    same = all(p["acc"] == parts[0]["acc"] for p in parts[1:]) and all(
        np.array_equal(s["err"], smcs[0]["err"]) and np.array_equal(s["quad"], smcs[0]["quad"]) for s in smcs)
    print(f"\nAccuracy (deterministic: {'identical in every' if same else 'DIFFERENT between the'} "
          f"{args.repeats} repeats; the first's):\n")
    for text in parts[0]["acc"].values():
        print(f"- {text}")
    print(f"\n## Timings: median (min-max) over {args.repeats} repeats\n")
    print("| what | wall | CPU |")
    print("|---|---|---|")
    for name in parts[0]["time"]:
        wall, cpu = (np.array([p["time"][name][k] for p in parts]) for k in (0, 1))
        scale, unit = (1e3, "ms") if wall.max() < 1 else (1, "s")
        print(f"| {name} | {spread(wall * scale)} {unit} | {spread(cpu * scale)} {unit} |")
    base = [p["time"][next(k for k in p["time"] if "(baseline)" in k)][0] for p in parts]
    one = [p["time"]["one target's whole interpolated plan"][0] for p in parts]
    print(f"\none interpolated plan / one target's iLQG share, paired: {spread(np.divide(one, base), 4)}")

    report_smc(args, smcs)


def report_smc(args, smcs):
    s0 = smcs[0]
    print(f"\n## 3. SMC, {args.particles} particles, {args.reaches} reaches of {s0['frames']} frames\n")
    lat = [s["lat"] * 1e3 for s in smcs]
    pooled = np.concatenate(lat)

    def over(fn, digits=2):
        return spread([fn(s) for s in smcs], digits)

    rows = [
        ("frames per second, mean over reaches (30 = a 30 Hz tracker)", over(lambda s: s["fps"].mean(), 1)),
        ("frames per second, worst reach", over(lambda s: s["fps"].min(), 1)),
        ("SMC wall per reach, s (mean over reaches)", over(lambda s: s["wall"].mean())),
        ("SMC CPU per reach, s", over(lambda s: s["cpu"].mean())),
        ("baseline: the exact posterior by quadrature (57 x 73 grid, every frame), wall per reach, s",
         over(lambda s: s["qwall"].mean())),
        ("SMC / quadrature wall, paired", over(lambda s: s["wall"].mean() / s["qwall"].mean())),
        ("per-frame latency, ms: median (pooled; repeats' own)",
         f"{np.median(pooled):.1f} ({spread([np.median(x) for x in lat], 1)})"),
        ("per-frame latency, ms: 99th percentile (pooled; repeats' own)",
         f"{np.percentile(pooled, 99):.1f} ({spread([np.percentile(x, 99) for x in lat], 1)})"),
        ("per-frame latency, ms: max (pooled; repeats' own)",
         f"{pooled.max():.0f} ({spread([x.max() for x in lat], 0)})"),
    ]
    print("Latency rows: the percentile over every frame of every repeat, and in brackets the median "
          "(min-max) of the repeats' own.\n")
    print("| figure | median (min-max) over the repeats |")
    print("|---|---|")
    for label, value in rows:
        print(f"| {label} | {value} |")
    print(f"\nresamplings per reach {s0['resample'].mean():.1f}, MH acceptance {s0['acc'].mean():.2f}\n")
    print("| posterior-mean error (cm, mean / median) | " + " | ".join(f"{p}%" for p in PCTS) + " |")
    print("|---|" + "---|" * len(PCTS))
    for label, e in (("SMC", s0["err"]), ("exact posterior of the atlas model (quadrature)", s0["quad"])):
        print(f"| {label} | " + " | ".join(f"{e[:, k].mean():.2f} / {np.median(e[:, k]):.2f}"
                                           for k in range(len(PCTS))) + " |")
    print("| today (results_inference.md, SMC 64 particles) | 6.53 / 5.83 | 3.10 / 2.98 | 1.37 / 1.52 | "
          "0.47 / 0.45 |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reaches", type=int, default=20)
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--points", type=int, default=20, help="random points of part (2)")
    ap.add_argument("--repeats", type=int, default=3, help="repeats of everything (at least 3)")
    args = ap.parse_args()
    if args.repeats < 3:
        ap.error("--repeats must be at least 3")
    load = lambda: " ".join(f"{x:.1f}" for x in os.getloadavg())  # noqa: E731
    print(f"# bench_atlas {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M:%S} UTC, load average "
          f"{load()}; {args.repeats} repeats")
    scene = ReachingScene.default()
    lo, hi, h = (v.numpy() if hasattr(v, "numpy") else v for v in table_rectangle(scene))
    bank = PlanBank(scene.body)
    parts, smcs = [], []
    with torch_threads(1):
        for _ in range(args.repeats):
            rng = np.random.default_rng(7)
            atlas, tables, part = build_part(scene, lo, hi, h)
            two = interpolation_part(scene, atlas, tables, rng.uniform(lo, hi, (args.points, 2)), bank)
            part["time"].update(two["time"])
            part["acc"].update(two["acc"])
            parts.append(part)
            smcs.append(smc_part(scene, tables, rng.uniform(lo, hi, (args.reaches, 2)), bank, args.particles))
        report(args, parts, smcs)
    print(f"\nload average at the end: {load()}")


if __name__ == "__main__":
    with ige.handlers.cache():
        main()
