"""Coordinated reaching (report Fig. 8a) over seeds: how often the two arms end on different
objects, and how well each estimates the other from its observed hand.

    python benchmarks/bench_coordination.py [--seeds 0:30,1000,12345,31337,99991,777777] [--repeats 1]

For each seed, one run of ``coordinate`` on the default scene (both arms nearer object 0):
whether the arms end on different objects, the switches, the frame of the first switch, the
final hand errors and the error of each arm's estimate of the other's hand (the EKF's filtered
state, from the other's noisy hand only). Prints the rate with a 95% lower bound and the means.

Timing: seconds per run (wall and process CPU) over the seeds, and with ``--repeats N`` N passes
over the seeds, each pass's mean per run as median (min-max) over the passes, beside the baseline
of each pass: both arms' plans to both objects from the start (``CoordinationScene.plan_both``, the
first of a run's replanning points), paired. The seeded figures must agree in every pass.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ppl_ige.models import coordination as cr
from ppl_ige.threads import torch_threads


def parse_seeds(text: str) -> list[int]:
    """``0:30,1000`` -> [0, ..., 29, 1000]."""
    out = []
    for part in text.split(","):
        if ":" in part:
            a, b = (int(v) for v in part.split(":"))
            out.extend(range(a, b))
        else:
            out.append(int(part))
    return out


def one_pass(scene, seeds) -> tuple[list, dict]:
    """Every seed once, then the baseline: ``(rows, {"wall", "cpu", "base_wall", "base_cpu"})``."""
    rows = []
    w0, c0 = time.perf_counter(), time.process_time()
    for s in seeds:
        t, c = time.perf_counter(), time.process_time()
        run = cr.coordinate(scene, seed=s)
        j = run.to_json()
        est = j["estimate_hand_error_m"]
        rows.append({"different": run.final_targets[0] != run.final_targets[1],
                     "switches": len(run.events),
                     "switch_frame": run.events[0]["frame"] if run.events else None,
                     "final": float(np.mean(j["final_hand_error_m"])),
                     "estimate": float(np.mean(est["mean"])), "estimate_max": float(np.max(est["max"])),
                     "seconds": time.perf_counter() - t, "cpu": time.process_time() - c})
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    b, bc = time.perf_counter(), time.process_time()
    for arm in range(2):                # the baseline: each arm's plans to both objects at t = 0
        scene.plan_both(arm, scene.start, scene.frames - 1)
    return rows, {"wall": wall / len(seeds), "cpu": cpu / len(seeds),
                  "base_wall": time.perf_counter() - b, "base_cpu": time.process_time() - bc}


def spread(values, digits=2) -> str:
    """``median (min-max)`` of ``values``."""
    return f"{np.median(values):.{digits}f} ({np.min(values):.{digits}f}-{np.max(values):.{digits}f})"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0:30,1000,12345,31337,99991,777777")
    parser.add_argument("--repeats", type=int, default=1,
                        help="passes over the seeds (the timings' median and range; the figures must agree)")
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds)
    scene = cr.CoordinationScene()
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}; {args.repeats} passes over {len(seeds)} seeds")
    with torch_threads(1):
        passes = [one_pass(scene, seeds) for _ in range(args.repeats)]
    rows = passes[0][0]
    figures = [[{k: v for k, v in r.items() if k not in ("seconds", "cpu")} for r in one]
               for one, _ in passes]
    if any(f != figures[0] for f in figures[1:]):
        print("NOTE: the seeded figures DIFFER between the passes; below: the first pass's")
    n, k = len(rows), sum(r["different"] for r in rows)
    lower = 1 - 3 / n if k == n else None
    print(f"{n} seeds: the arms end on different objects in {k} ({k / n:.2f})"
          + (f"; 95% lower bound about {lower:.2f} (rule of three)" if lower else ""))
    frames = [r["switch_frame"] for r in rows if r["switch_frame"] is not None]
    print(f"switches per run: {np.mean([r['switches'] for r in rows]):.2f}; mean frame of the first "
          f"{np.mean(frames):.1f}")
    print(f"final hand error: mean {1e3 * np.mean([r['final'] for r in rows]):.3f} mm")
    print(f"estimated hand of the other: mean error {1e3 * np.mean([r['estimate'] for r in rows]):.1f} mm, "
          f"worst frame {1e3 * max(r['estimate_max'] for r in rows):.1f} mm")
    print(f"seconds per run: {np.mean([r['seconds'] for r in rows]):.2f}")
    t = {k: [p[k] for _, p in passes] for k in passes[0][1]}
    print(f"per run over the seeds of the first pass, median (min-max): wall "
          f"{spread([r['seconds'] for r in rows])} s, CPU {spread([r['cpu'] for r in rows])} s")
    print(f"{args.repeats} passes, each pass's mean per run, median (min-max) over the passes: wall "
          f"{spread(t['wall'])} s, CPU {spread(t['cpu'])} s"
          + (" (the figures identical in every pass)" if args.repeats > 1 and
             all(f == figures[0] for f in figures) else ""))
    print(f"baseline of the same pass, both arms' plans to both objects at t = 0 (2 batched iLQG calls): "
          f"wall {spread(t['base_wall'])} s, CPU {spread(t['base_cpu'])} s; a run / the baseline, paired: "
          f"wall {spread(np.divide(t['wall'], t['base_wall']), 1)}, "
          f"CPU {spread(np.divide(t['cpu'], t['base_cpu']), 1)}")
    print(f"load average at the end {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
