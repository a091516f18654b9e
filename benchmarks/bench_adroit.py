"""Learned local models on the ADROIT pen against iLQG on the true model (issue 17, first figures).

For each of the pen's candidate turns (``models/manipulation/adroit_pen.PEN_TURNS``) the learner
(``LearnedLocalModels``, the toy hand's, unchanged) runs ``--iterations`` iterations of
``--samples`` rollouts; iLQG plans the same task on the true model. Reported per turn: the learning
curve (mean sample cost against iteration and cumulative trials), the first trial count whose cost
is within 10% of iLQG's, the pen's final angle error, and the learner's wall time split into
rollouts, fitting and LQG (its ``IterationRecord``s).

Both costs are of the same task; the learner's is the mean over its exploring rollouts, iLQG's the
cost of its noise-free nominal trajectory, so "within 10%" is a first look, not the paper's
comparison on the same noisy rollouts.

    python benchmarks/bench_adroit.py                          # 10 iterations x 5 samples, T = 30
    python benchmarks/bench_adroit.py --plot docs/adroit_pen.png
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--samples", type=int, default=5)
    ap.add_argument("--horizon", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", default="", help="write the learning curves there (PNG)")
    args = ap.parse_args()

    import ppl_ige as ige
    from ppl_ige.models.manipulation.adroit_pen import PEN_TURNS, pen_task
    from ppl_ige.physics.adroit import AdroitBody
    from ppl_ige.planning.local_models import LearnedLocalModels

    pen = AdroitBody("pen", horizon=args.horizon)
    rot = [pen.model.jnt_qposadr[pen.model.joint(n).id] for n in ("OBJRx", "OBJRy")]
    rows, curves = [], {}
    for turn, delta in PEN_TURNS.items():
        task = pen_task(pen, turn, horizon=args.horizon)
        target = pen.start[rot] + np.asarray(delta)
        t0 = time.perf_counter()
        records = []
        plan = LearnedLocalModels(
            iterations=args.iterations, samples=args.samples, seed=args.seed, init_std=0.1
        )(pen, task, callback=lambda i, r: records.append(r))
        wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        reference = ige.plan(pen, task, warm_start=np.tile(pen.u_rest, (args.horizon, 1)))
        ilqg_wall = time.perf_counter() - t0
        ilqg_cost = float(np.asarray(reference.cost))
        costs = np.asarray(plan.costs)
        trials = args.samples * np.arange(1, len(costs) + 1)
        within = np.flatnonzero(costs <= 1.1 * ilqg_cost)
        error = np.median(np.linalg.norm(plan.sample_states[:, -1][:, rot] - target, axis=-1))
        ilqg_error = float(np.linalg.norm(np.asarray(reference.states)[-1, rot] - target))
        split = {k: sum(getattr(r, f"seconds_{k}") for r in records) for k in ("rollouts", "fitting", "lqg")}
        curves[turn] = (trials, costs, ilqg_cost)
        rows.append(
            (
                turn,
                costs[0],
                costs[-1],
                ilqg_cost,
                int(trials[within[0]]) if len(within) else None,
                error,
                ilqg_error,
                wall,
                split,
                ilqg_wall,
                int(np.asarray(reference.iterations)),
            )
        )
    print(
        f"ADROIT pen, T = {args.horizon} steps of {pen.dt:g} s, {args.iterations} iterations x "
        f"{args.samples} samples, seed {args.seed}"
    )
    print(
        "| turn | learned cost, initial -> final | iLQG cost | trials to within 10% of iLQG | angle error "
        "learned / iLQG (rad) | learner wall (rollouts / fitting / LQG) | iLQG wall (iterations) |"
    )
    print("|---|---|---|---|---|---|---|")
    for turn, c0, c1, ci, n10, e, ei, wall, split, iw, it in rows:
        print(
            f"| {turn} | {c0:.2f} -> {c1:.2f} | {ci:.2f} | {n10 if n10 is not None else 'not reached'} | "
            f"{e:.3f} / {ei:.3f} | {wall:.1f} s ({split['rollouts']:.1f} / {split['fitting']:.1f} / "
            f"{split['lqg']:.1f}) | {iw:.1f} s ({it}) |"
        )
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.5, 3.6))
        for k, (turn, (trials, costs, ilqg_cost)) in enumerate(curves.items()):
            color = f"C{k}"
            ax.plot(trials, costs, "o-", color=color, label=f"{turn}: learned")
            ax.axhline(ilqg_cost, color=color, ls="--", lw=1)
        ax.set_xlabel("trials (rollouts on the hand)")
        ax.set_ylabel("mean cost")
        ax.set_title("ADROIT pen: learned local models (dashed: iLQG on the true model)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"figure: {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
