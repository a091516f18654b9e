"""Learning curves and timing of the learned-local-models planner on the twirling hand.

Like Fig. 7b, c of the report (Kumar, Todorov & Levine 2016): cost against iteration for
three hold-pose skills and for twirling the cylinder in both directions, each learned from
``samples * (iterations + 1)`` rollouts (55 at the defaults, the paper's "tens of trials per
skill"), against iLQG on the true MuJoCo model as the reference optimum (the better of a
cold start and a start from the learned controls; derivatives by ``mjd_transitionFD`` at
every step). Also the time per learning iteration and its split into rollouts, fitting
(Gaussian mixture prior + per-step dynamics) and the KL-bounded LQG step.

    python benchmarks/bench_manipulation.py [--iterations 10] [--samples 5] [--seeds 0 1]
                                            [--plot docs/manipulation.png] [--repeats 1]

With ``--repeats N`` every skill is learned N times over (the costs, seeded, must agree: the script
says whether they do; the table is the first pass's), and the timings are given as median
(min-max) over the passes, wall and process CPU, beside the baseline of the same pass: iLQG on the
true model from cold (the reference optimum's run), as a paired ratio.
"""

from __future__ import annotations

import argparse
import os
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
    :returns: ``(cold cost, warm cost, wall seconds of the cold run, its CPU seconds)``.
    """
    from ppl_ige.planning.ilqg import ILQG

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ilqg = ILQG(derivative_skip=1, warn=False)
        t0, c0 = time.perf_counter(), time.process_time()
        cold = ilqg(body, task)
        seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
        warm = ilqg(body, task, warm_start=warm_controls)
    return float(cold.cost), float(warm.cost), seconds, cpu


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


def one_pass(M, body, args) -> dict:
    """Every skill once: the learning curves, the table's rows, the iterations' split and the
    timings (wall and CPU of each skill's learning, per seed, and of its iLQG reference)."""
    from ppl_ige.planning.local_models import LearnedLocalModels

    results, split, rows, time_s = {}, [], [], {}
    for name, task in skills(M, body):
        curves, walls, cpus, plans = [], [], [], []
        for seed in args.seeds:
            planner = LearnedLocalModels(iterations=args.iterations, samples=args.samples, seed=seed)
            t0, c0 = time.perf_counter(), time.process_time()
            plan = planner(body, task)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            curves.append(plan.costs)
            plans.append(plan)
            split.extend(plan.history[:-1])
        best = min(plans, key=lambda p: p.costs[-1])
        cold, warm, ilqg_s, ilqg_cpu = reference_cost(body, task, best.controls)
        time_s[name] = {"learn": (np.mean(walls), np.mean(cpus)), "ilqg": (ilqg_s, ilqg_cpu)}
        results[name] = {"costs": curves, "reference": min(cold, warm)}
        c = np.array(curves)
        rows.append(
            f"{name:<16}{c[:, 0].mean():>10.3f}{c[:, -1].mean():>10.3f}{(c[:, -1] / c[:, 0]).mean():>8.3f}"
            f"{cold:>11.3f}{warm:>11.3f}{np.mean(walls):>9.1f}{ilqg_s:>8.1f}"
        )
    return {"results": results, "split": split, "rows": rows, "time": time_s}


def spread(values, digits=3) -> str:
    """``median (min-max)`` of ``values``."""
    v = np.asarray(values, dtype=float)
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


def report_repeats(passes):
    """The timings of every pass, median (min-max) over the passes, beside the iLQG baseline."""
    same = all(p["rows"][i].split()[:-2] == passes[0]["rows"][i].split()[:-2]
               for p in passes for i in range(len(p["rows"])))
    print(f"\n{len(passes)} passes; the costs (table above: the first pass's) are "
          f"{'identical in all' if same else 'DIFFERENT between the'} passes.")
    it = [np.array([[h.seconds_rollouts, h.seconds_fitting, h.seconds_lqg] for h in p["split"]]).sum(1)
          for p in passes]
    print(f"per learning iteration, each pass's median / mean, median (min-max) over the passes: median "
          f"{spread([np.median(t) for t in it])} s, mean {spread([np.mean(t) for t in it])} s")
    print("per skill, wall | CPU (s), median (min-max) over the passes; learning: the mean over the seeds; "
          "baseline: iLQG on the true model, cold, the same pass:")
    for name in passes[0]["time"]:
        (lw, lc), (bw, bc) = (list(zip(*(p["time"][name][k] for p in passes))) for k in ("learn", "ilqg"))
        ratio = [a / b for a, b in zip(lw, bw)]
        print(f"  {name:<16} learn {spread(lw, 2)} | {spread(lc, 2)}; iLQG {spread(bw, 2)} | "
              f"{spread(bc, 2)}; learn / iLQG wall, paired {spread(ratio, 1)}")
    total = [[sum(p["time"][n][k][0] for n in p["time"]) for k in ("learn", "ilqg")] for p in passes]
    learn, ilqg = zip(*total)
    print(f"  all skills: learn {spread(learn, 1)} s, iLQG {spread(ilqg, 2)} s; "
          f"paired ratio {spread([a / b for a, b in total], 1)}")


def main(argv=None):
    """Run the benchmark and print its table (see the module docstring for the options)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--samples", type=int, default=5)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--plot", default="docs/manipulation.png")
    ap.add_argument("--repeats", type=int, default=1,
                    help="passes over every skill (the timings' median and range; the costs must agree)")
    args = ap.parse_args(argv)

    from ppl_ige.models import manipulation as M

    body = M.build_hand()
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}; {args.repeats} passes")
    print(
        f"{args.samples} rollouts x {args.iterations + 1} batches = "
        f"{args.samples * (args.iterations + 1)} rollouts per skill; seeds {args.seeds}; T = {body.horizon}"
    )
    passes = [one_pass(M, body, args) for _ in range(args.repeats)]
    results, split = passes[0]["results"], passes[0]["split"]
    print(
        f"{'skill':<16}{'initial':>10}{'learned':>10}{'ratio':>8}{'iLQG cold':>11}{'iLQG warm':>11}"
        f"{'learn s':>9}{'iLQG s':>8}"
    )
    print(*passes[0]["rows"], sep="\n")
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
    if args.repeats > 1:
        report_repeats(passes)
    if args.plot:
        plot(results, args.plot)
        print(f"\nwrote {args.plot}")
    print(f"load average at the end {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
