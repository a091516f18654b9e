"""Coordinated reaching (report Fig. 8a) over seeds: how often the two arms end on different
objects, and how well each estimates the other from its observed hand.

    python benchmarks/bench_coordination.py [--seeds 0:30,1000,12345,31337,99991,777777]

For each seed, one run of ``coordinate`` on the default scene (both arms nearer object 0):
whether the arms end on different objects, the switches, the frame of the first switch, the
final hand errors and the error of each arm's estimate of the other's hand (the EKF's filtered
state, from the other's noisy hand only). Prints the rate with a 95% lower bound and the means.
"""

from __future__ import annotations

import argparse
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0:30,1000,12345,31337,99991,777777")
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds)
    scene = cr.CoordinationScene()
    rows = []
    with torch_threads(1):
        for s in seeds:
            t = time.perf_counter()
            run = cr.coordinate(scene, seed=s)
            j = run.to_json()
            est = j["estimate_hand_error_m"]
            rows.append({"different": run.final_targets[0] != run.final_targets[1],
                         "switches": len(run.events),
                         "switch_frame": run.events[0]["frame"] if run.events else None,
                         "final": float(np.mean(j["final_hand_error_m"])),
                         "estimate": float(np.mean(est["mean"])), "estimate_max": float(np.max(est["max"])),
                         "seconds": time.perf_counter() - t})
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


if __name__ == "__main__":
    main()
