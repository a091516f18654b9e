"""Benchmark: iLQG plans for the 16 default reaching targets, from cold.

Prints the wall and CPU time to plan all 16 targets (a fresh body, so no MjData, batch
or thread pool is reused, and no plan is cached), iterations and final hand errors per
target, the per-phase split, and the same for a few planner settings. Every timing is
printed as median (min-max) over ``--repeats``, wall and CPU, beside a baseline planned in the
same repeat (``ILQG(threads=1)``: the same plans with one thread for the finite differences; the
ratio is paired by repeat; ``--no-baseline`` leaves it out). The load average
is printed too: on a shared machine wall times swing with it, so a calibration (MuJoCo's
step and finite-difference times against their quiet-machine values) estimates the CPU time
the plans would take on a quiet machine.

    python benchmarks/bench_planning.py [--repeats 5] [--variants] [--no-baseline]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings


def calibrate():
    """Microseconds per ``mj_step`` and per ``mjd_transitionFD`` of the arm, now (CPU time).

    NOTES.md measured 2.6 us and 31 us on this machine when it was quiet; the ratio says how
    much the current load inflates CPU-bound work."""
    import mujoco
    import numpy as np

    from ppl_ige.physics import build_arm

    body = build_arm()
    d = mujoco.MjData(body.model)
    d.qpos[:] = body.start[:6]
    A, B = np.zeros((12, 12)), np.zeros((12, 6))
    c = time.process_time()
    for _ in range(20000):
        mujoco.mj_step(body.model, d)
    step = (time.process_time() - c) / 20000 * 1e6
    c = time.process_time()
    for _ in range(2000):
        mujoco.mjd_transitionFD(body.model, d, 1e-6, False, A, B, None, None)
    fd = (time.process_time() - c) / 2000 * 1e6
    return step, fd


def plan_once(planner_kw):
    from ppl_ige.physics import build_arm, default_targets
    from ppl_ige.planning import ILQG, ReachTask

    t0 = time.perf_counter()
    body = build_arm()
    build = time.perf_counter() - t0
    task = ReachTask("hand", default_targets(0.75))
    planner = ILQG(**planner_kw)
    w0, c0 = time.perf_counter(), time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        plan = planner(body, task)
    return plan, time.perf_counter() - w0, time.process_time() - c0, build


def spread(values, digits=3) -> str:
    """``median (min-max)`` of ``values``."""
    return f"{statistics.median(values):.{digits}f} ({min(values):.{digits}f}-{max(values):.{digits}f})"


BASELINE = {"threads": 1}
"""The baseline planned in every repeat of the default planner: one finite-difference thread."""


def summarize(name, planner_kw, repeats, baseline=None):
    runs, base = [], []
    for _ in range(repeats):                 # the baseline right after, in the same repeat
        runs.append(plan_once(planner_kw))
        if baseline is not None:
            base.append(plan_once(baseline))
    walls = [r[1] for r in runs]
    cpus = [r[2] for r in runs]
    plan = runs[-1][0]
    phases = {k: statistics.median(r[0].timing[k] for r in runs) for k in plan.timing}
    print(f"\n== {name}: {planner_kw or 'defaults'}")
    print(
        f"   plan 16 targets: wall median {statistics.median(walls):.3f} s (min {min(walls):.3f}, "
        f"first {walls[0]:.3f}); CPU median {statistics.median(cpus):.3f} s"
    )
    print(f"   over {repeats} repeats, median (min-max): wall {spread(walls)} s, CPU {spread(cpus)} s")
    if base:
        bw, bc = [r[1] for r in base], [r[2] for r in base]
        print(f"   baseline of the same repeats, ILQG({BASELINE}): wall {spread(bw)} s, CPU {spread(bc)} s; "
              f"iterations {base[-1][0].iterations.tolist()}")
        ratio_w, ratio_c = [w / b for w, b in zip(walls, bw)], [c / b for c, b in zip(cpus, bc)]
        print(f"   default / baseline, paired by repeat: wall {spread(ratio_w, 2)}, CPU {spread(ratio_c, 2)}")
    print("   phases (median s): " + ", ".join(f"{k} {v:.3f}" for k, v in phases.items()))
    print(f"   iterations {plan.iterations.tolist()} (total goal-iterations {int(plan.iterations.sum())})")
    print(
        f"   final hand error mm: max {1000 * plan.final_error.max():.2f}, "
        f"mean {1000 * plan.final_error.mean():.2f}; converged {int(plan.converged.sum())}/16; "
        f"body build {runs[0][3] * 1000:.1f} ms"
    )
    return statistics.median(walls), statistics.median(cpus), plan


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--variants", action="store_true", help="also time other planner settings")
    ap.add_argument("--no-baseline", action="store_true", help="leave out the baseline of every repeat")
    args = ap.parse_args(argv)
    t = time.perf_counter()
    import ppl_ige.physics  # noqa: F401
    import ppl_ige.planning  # noqa: F401

    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; imports {time.perf_counter() - t:.2f} s; "
          f"cpus {os.cpu_count()}; load average {os.getloadavg()}")
    step, fd = calibrate()
    inflation = 0.5 * (step / 2.6 + fd / 31.0)
    print(
        f"calibration: mj_step {step:.2f} us, mjd_transitionFD {fd:.1f} us (quiet machine: 2.6, 31) "
        f"-> CPU work inflated x{inflation:.2f} by the current load"
    )
    _, cpu, _ = summarize("default ILQG", {}, args.repeats, None if args.no_baseline else BASELINE)
    print(f"   load-normalized CPU estimate: {cpu / inflation:.3f} s")
    if args.variants:
        for kw in (
            {"derivative_skip": 1},
            {"derivative_skip": 4},
            {"derivative_skip": 16},
            {"warm_start": "none"},
            {"regularization": "state"},
            {"threads": 1},
        ):
            summarize("variant", kw, max(3, args.repeats // 2))
    print(f"\nload average at the end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
