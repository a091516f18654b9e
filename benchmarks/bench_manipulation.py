"""Learning curves and timing of the learned-local-models planner on the twirling hand.

Like Fig. 7b, c of the report (Kumar, Todorov & Levine 2016): cost against iteration for
three hold-pose skills and for twirling the cylinder in both directions, each learned from
``samples * (iterations + 1)`` rollouts (55 at the defaults, the paper's "tens of trials per
skill"), against iLQG on the true MuJoCo model as the reference optimum (the better of a
cold start and a start from the learned controls; derivatives by ``mjd_transitionFD`` at
every step). Also the time per learning iteration and its split into rollouts, fitting
(Gaussian mixture prior + per-step dynamics) and the KL-bounded LQG step.

    python benchmarks/bench_manipulation.py [--iterations 10] [--samples 5] [--seeds 0 1]
                                            [--plot docs/manipulation.png]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np


def skills(M, body):
    """The five skills of the learning curves, as ``(label, task)`` pairs.

    :param M: the ``ppl_ige.models.manipulation`` module.
    :param body: the hand.
    """
    return [
        ("hold spread", M.hold_task(body, "spread")),
        ("hold curl", M.hold_task(body, "curl")),
        ("hold hook", M.hold_task(body, "hook")),
        ("twirl ccw 0.8", M.twirl_task(body, 1, 0.8)),
        ("twirl cw 0.8", M.twirl_task(body, -1, 0.8)),
    ]


def reference_cost(body, task, warm_controls):
    """iLQG on the true model, the reference optimum (derivatives at every step).

    :param warm_controls: (T, nu) the learned controls, iLQG's second start.
    :returns: ``(cold cost, warm cost, seconds of the cold run)``.
    """
    from ppl_ige.planning.ilqg import ILQG

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ilqg = ILQG(derivative_skip=1, warn=False)
        t0 = time.perf_counter()
        cold = ilqg(body, task)
        seconds = time.perf_counter() - t0
        warm = ilqg(body, task, warm_start=warm_controls)
    return float(cold.cost), float(warm.cost), seconds


def plot(results, path):
    """Draw the learning curves (mean and the seeds' range) against the iLQG reference.

    :param results: label -> ``{"costs": (seeds, iterations + 1), "reference": float}``.
    :param path: the image file to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, kind, title in (
        (axes[0], "hold", "(b) hold a pose"),
        (axes[1], "twirl", "(c) twirl the cylinder"),
    ):
        names = [n for n in results if n.startswith(kind)]
        for colour, name in zip(colours, names):
            curves = np.array(results[name]["costs"])
            it = np.arange(curves.shape[1])
            ax.plot(it, curves.mean(0), "o-", color=colour, label=name)
            if len(curves) > 1:
                ax.fill_between(it, curves.min(0), curves.max(0), color=colour, alpha=0.2)
            ax.axhline(results[name]["reference"], color=colour, ls="--", lw=1)
        ax.set_yscale("log")
        ax.set_xlabel("iteration (5 rollouts each)")
        ax.set_ylabel("cost of the controller's rollouts")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.suptitle("Learned local models on the MuJoCo hand (dashed: iLQG on the true model)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    """Run the benchmark and print its table (see the module docstring for the options)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--samples", type=int, default=5)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--plot", default="docs/manipulation.png")
    args = ap.parse_args(argv)

    from ppl_ige.models import manipulation as M
    from ppl_ige.planning.local_models import LearnedLocalModels

    body = M.build_hand()
    results, split = {}, []
    print(
        f"{args.samples} rollouts x {args.iterations + 1} batches = "
        f"{args.samples * (args.iterations + 1)} rollouts per skill; seeds {args.seeds}; T = {body.horizon}"
    )
    print(
        f"{'skill':<16}{'initial':>10}{'learned':>10}{'ratio':>8}{'iLQG cold':>11}{'iLQG warm':>11}"
        f"{'learn s':>9}{'iLQG s':>8}"
    )
    for name, task in skills(M, body):
        curves, walls, plans = [], [], []
        for seed in args.seeds:
            planner = LearnedLocalModels(iterations=args.iterations, samples=args.samples, seed=seed)
            t0 = time.perf_counter()
            plan = planner(body, task)
            walls.append(time.perf_counter() - t0)
            curves.append(plan.costs)
            plans.append(plan)
            split.extend(plan.history[:-1])
        best = min(plans, key=lambda p: p.costs[-1])
        cold, warm, ilqg_s = reference_cost(body, task, best.controls)
        results[name] = {"costs": curves, "reference": min(cold, warm)}
        c = np.array(curves)
        print(
            f"{name:<16}{c[:, 0].mean():>10.3f}{c[:, -1].mean():>10.3f}{(c[:, -1] / c[:, 0]).mean():>8.3f}"
            f"{cold:>11.3f}{warm:>11.3f}{np.mean(walls):>9.1f}{ilqg_s:>8.1f}"
        )
    r = np.array([[h.seconds_rollouts, h.seconds_fitting, h.seconds_lqg] for h in split])
    total = r.sum(1)
    print(
        f"\nper learning iteration ({len(split)} iterations): mean {total.mean():.3f} s, median "
        f"{np.median(total):.3f} s"
    )
    for label, col in zip(("rollouts", "fitting (GMM prior + dynamics)", "KL-bounded LQG"), r.T):
        print(
            f"  {label:<32} mean {col.mean():.3f} s  median {np.median(col):.3f} s  "
            f"({100 * col.sum() / r.sum():.0f}%)"
        )
    if args.plot:
        plot(results, args.plot)
        print(f"\nwrote {args.plot}")


if __name__ == "__main__":
    main()
