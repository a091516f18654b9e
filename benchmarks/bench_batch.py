"""``ppl-ige batch reach`` on a small batch: 24 human-like reaches, with no place named (the run
decides: ``models/batch/placement.py``), in this process (``--workers 0``), and on 1 and 2 workers.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_batch.py [--recordings 24] [--repeats 3]

The recordings are minimum-jerk reaches (Flash & Hogan 1985; ``models/reaching/minimum_jerk.py``)
from the built-in scene's start to its targets in turn, 0.4-1.3 s long after a 0-0.5 s rest, held
0.3 s, seen with 8 mm of noise (seeds ``[60000, i]``): what a person's reaches look like, made
by no model. Each configuration is a fresh ``ppl-ige batch reach --json`` process (start-up,
imports, plans and every recording, by the timed model, ``batch``'s default), ``--repeats``
rounds with the configurations' order rotating. Prints per configuration the process's wall time
and the run's own ``wall_s`` (from the tables opening to the last row), median (min-max), the
ratios paired by round against ``--workers 0`` (the baseline of the same run), and what the
undecided run chose (its stderr line).
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CONFIGS = {"decides": [], "workers 0": ["--workers", "0"], "workers 1": ["--workers", "1"],
           "workers 2": ["--workers", "2"]}


def write_reaches(folder: Path, n: int) -> None:
    """``n`` minimum-jerk reaches of the built-in scene as CSV recordings (module docstring)."""
    from ppl_ige.models.reaching.minimum_jerk import minimum_jerk_reach
    from ppl_ige.models.reaching.scene import ReachingScene

    scene = ReachingScene.default()
    for i in range(n):
        rng = np.random.default_rng([60000, i])
        duration, rest = rng.uniform(0.4, 1.3), rng.uniform(0.0, 0.5)
        y, _ = minimum_jerk_reach(scene.hand_start(), scene.targets[i % len(scene.targets)], duration, rest,
                                  0.3, scene.body.dt, 0.008, [60000, i, 1])
        with open(folder / f"reach_{i:03d}.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(("x", "y", "z"))
            w.writerows(y.tolist())


def run_batch(folder: Path, out: Path, extra: list[str]) -> dict:
    """One ``batch reach`` process: its wall time, its summary and its stderr."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    cmd = [sys.executable, "-m", "ppl_ige.models.cli", "batch", "reach", "--observations", str(folder),
           "--out", str(out), "--overwrite", "--json", *extra]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()[-500:]}")
    return {"wall": wall, "summary": json.loads(p.stdout), "stderr": p.stderr.strip()}


def spread(v) -> str:
    v = np.asarray(v, dtype=float)
    return f"{np.median(v):.2f} ({v.min():.2f}-{v.max():.2f})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recordings", type=int, default=24)
    ap.add_argument("--repeats", type=int, default=3, help="rounds of every configuration (at least 3)")
    args = ap.parse_args()
    if args.repeats < 3:
        ap.error("--repeats must be at least 3")
    print(f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}; {args.recordings} recordings, "
          f"{args.repeats} rounds")
    names = list(CONFIGS)
    results = {k: [] for k in names}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "reaches"
        folder.mkdir()
        write_reaches(folder, args.recordings)
        for r in range(args.repeats):
            for k in names[r % len(names):] + names[: r % len(names)]:
                results[k].append(run_batch(folder, Path(tmp) / "out.csv", CONFIGS[k]))
    base = [x["wall"] for x in results["workers 0"]]
    print("| configuration | process wall s | run wall_s | process wall / workers 0, paired | workers used |")
    print("|---|---|---|---|---|")
    for k in names:
        walls = [x["wall"] for x in results[k]]
        used = sorted({x["summary"]["workers"] for x in results[k]})
        print(f"| {k} | {spread(walls)} | {spread([x['summary']['wall_s'] for x in results[k]])} | "
              f"{spread([a / b for a, b in zip(walls, base)])} | {used} |")
    one, two = ([x["wall"] for x in results[k]] for k in ("workers 1", "workers 2"))
    print(f"\nworkers 1 / workers 2, paired by round: {spread([a / b for a, b in zip(one, two)])}")
    said = {line for x in results["decides"] for line in x["stderr"].splitlines() if "this process" in line}
    print("the undecided run said:", *sorted(said), sep="\n  ")
    print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
