"""Learned local models on the ADROIT hand against iLQG on the true model, and reading the skill's
goal from what an observer sees (issue 17).

Two skills of the ADROIT pen scene (``models/manipulation/adroit_pen``): **reorient** (turn the
pen's axis by 0.3 rad: yaw+, yaw-, pitch+, pitch-) and **twirl** (spin it 0.5 rad about its own
axis, either way). Measured as Kumar, Todorov & Levine (2016) report theirs:

* **learning curves**: per candidate goal and seed, the mean cost of the iteration's N exploring
  rollouts (the paper's curve) and the cost of the iteration's controller run once without
  exploration noise, against iteration and cumulative trials;
* **trials to within 10% of iLQG**: the trials behind the first controller whose noise-free cost is
  within 10% of iLQG's on the true model (derivatives at every step, from the servos' rest
  targets), both costs of one noise-free rollout on MuJoCo;
* **success on fresh starts**: the final controller and iLQG's closed-loop policy run from 20 starts
  the learner never saw (the pen's angles perturbed by 0.02 rad and the hand's joints by 0.01 rad,
  std, then settled at rest); success is the skill's angle within half its turn of the target at
  the end with the pen still in the hand (its centre within 3 cm of the start);
* **wall time per iteration**, split into rollouts, fitting and LQG (``IterationRecord``);
* **goal reading**: demonstrations of every candidate by iLQG on the true model (the reference's
  plan, every step's derivatives) run closed loop with its own gains and 0.02 rad of servo noise
  (a controller the observer does not have), seen only through the fingertips and the pen's two
  ends with sensor noise of each level; the observer's skills are learned (seed 0) and its filter
  assumes the motion noise their local models measured (``motion_noise="learned"``); the rate at
  which the final MAP goal is right, over ``--demos`` demonstrations per skill.

    python benchmarks/bench_adroit.py                                   # the full run, ~10 min
    python benchmarks/bench_adroit.py --plot docs/adroit_pen.png --markdown benchmarks/results_adroit.md
    python benchmarks/bench_adroit.py --iterations 3 --seeds 1 --demos 8   # a quick look
"""

from __future__ import annotations

import argparse
import time

import numpy as np

START_NOISE = {"object": 0.02, "hand": 0.01}
"""The fresh starts' perturbation: std of the pen's angles (rad) and of the hand's joints (rad)."""


def noise_free_cost(body, task, ctrl, x0=None):
    """One rollout of a linear-Gaussian controller's mean ``u = K x + k`` from ``x0``: (cost, states)."""
    x0 = body.start if x0 is None else x0
    X, U = body.closed_loop(x0[None], ctrl.k[None], ctrl.K[None], np.zeros((1, ctrl.horizon + 1, body.nx)))
    return float(task.total_cost(X, U)[0]), X[0]


def ilqg_reference(body, task):
    """iLQG on the true model (derivatives at every step, up to 100 iterations, from the servos'
    rest targets), through ``ige.plan``, so the demonstrator's plans (the same call) come from the
    cache: (cost, plan, seconds)."""
    import ppl_ige as ige
    from ppl_ige.planning.ilqg import ILQG

    T = task.horizon
    t0 = time.perf_counter()
    plan = ige.plan(
        body,
        task,
        planner=ILQG(derivative_skip=1, warn=False),
        horizon=T,
        warm_start=np.tile(body.u_rest, (T, 1)),
    )
    return float(np.asarray(plan.cost)), plan, time.perf_counter() - t0


def fresh_starts(body, n, seed, settle=40):
    """``n`` starts around ``body.start``: the pen's angles and the hand's joints perturbed
    (START_NOISE), then ``settle`` control steps with the servos at rest, so each start is a
    physically consistent resting grasp (a perturbed pen would otherwise start inside a finger)."""
    from ppl_ige.models.manipulation.adroit_pen import _joint_indices

    rng = np.random.default_rng(seed)
    pen = _joint_indices(body, ("OBJRx", "OBJRy", "OBJRz"))
    obj = _joint_indices(body, ("OBJTx", "OBJTy", "OBJTz", "OBJRx", "OBJRy", "OBJRz"))
    hand = [i for i in range(body.nq) if i not in obj]
    X0 = np.tile(body.start, (n, 1))
    X0[:, pen] += rng.normal(0, START_NOISE["object"], (n, len(pen)))
    X0[:, hand] += rng.normal(0, START_NOISE["hand"], (n, len(hand)))
    X, _ = body.closed_loop(X0, np.tile(body.u_rest, (n, settle, 1)))
    return X[:, -1]


def success(body, skill, goal_angle, X):
    """Which final states ``X`` (n, nx) reached the skill's target (see the module docstring)."""
    from ppl_ige.models.manipulation.adroit_pen import _joint_indices

    pos = _joint_indices(body, ("OBJTx", "OBJTy", "OBJTz"))
    if skill == "reorient":
        idx = _joint_indices(body, ("OBJRx", "OBJRy"))
        delta = np.asarray(goal_angle)
    else:
        idx = _joint_indices(body, ("OBJRz",))
        delta = np.asarray([goal_angle])
    target = body.start[idx] + delta
    err = np.linalg.norm(X[:, idx] - target, axis=1)
    held = np.linalg.norm(X[:, pos] - body.start[pos], axis=1) < 0.03
    return (err < np.linalg.norm(delta) / 2) & held


def learn_and_measure(body, skill, name, task, seed, iterations, samples, starts, reference):
    """Learn one candidate's skill and measure it (the module docstring's quantities)."""
    from ppl_ige.models.manipulation.adroit_pen import LEARNER_OPTIONS, PEN_TURNS, PEN_TWIRLS
    from ppl_ige.planning.local_models import LearnedLocalModels

    t0 = time.perf_counter()
    plan = LearnedLocalModels(iterations=iterations, samples=samples, seed=seed, **LEARNER_OPTIONS)(
        body, task
    )
    wall = time.perf_counter() - t0
    ctrls = [r.controller for r in plan.history]
    clean = np.array([noise_free_cost(body, task, c)[0] for c in ctrls])
    ref_cost, ref, ilqg_wall = reference
    within = np.flatnonzero(clean <= 1.1 * ref_cost)
    goal = PEN_TURNS[name] if skill == "reorient" else PEN_TWIRLS[name]
    final = plan.controller
    n = len(starts)
    XL, _ = body.closed_loop(
        starts,
        np.tile(final.k, (n, 1, 1)),
        np.tile(final.K, (n, 1, 1, 1)),
        np.zeros((n, final.horizon + 1, body.nx)),
    )
    XI, _ = body.closed_loop(
        starts,
        np.tile(ref.controls, (n, 1, 1)),
        np.tile(ref.gains, (n, 1, 1, 1)),
        np.tile(ref.states, (n, 1, 1)),
    )
    split = {
        k: float(np.mean([getattr(r, f"seconds_{k}") for r in plan.history[:-1]]))
        for k in ("rollouts", "fitting", "lqg")
    }
    return {
        "skill": skill,
        "goal": name,
        "seed": seed,
        "sample_costs": np.asarray(plan.costs),
        "clean_costs": clean,
        "trials": samples * np.arange(len(clean)),
        "ilqg_cost": ref_cost,
        "trials_to_10pct": int(samples * within[0]) if len(within) else None,
        "success_learned": float(success(body, skill, goal, XL[:, -1]).mean()),
        "success_ilqg": float(success(body, skill, goal, XI[:, -1]).mean()),
        "wall": wall,
        "split": split,
        "ilqg_wall": ilqg_wall,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=20)
    ap.add_argument("--samples", type=int, default=5)
    ap.add_argument("--horizon", type=int, default=30)
    ap.add_argument("--seeds", type=int, default=3, help="learning seeds per candidate goal")
    ap.add_argument("--starts", type=int, default=20, help="fresh starts per learned skill")
    ap.add_argument("--demos", type=int, default=20, help="demonstrations per skill for goal reading")
    ap.add_argument("--noise", default="0.002,0.01,0.03,0.1", help="sensor noise levels (m)")
    ap.add_argument("--plot", default="", help="write the figure there (PNG)")
    ap.add_argument("--markdown", default="", help="write the tables there")
    args = ap.parse_args()

    import ppl_ige as ige
    from ppl_ige.models.manipulation.adroit_pen import (
        ADROIT_SKILLS,
        LEARNER_OPTIONS,
        adroit_goal_tasks,
    )
    from ppl_ige.models.manipulation.goal_reading import goal_reading, ilqg_demonstrations
    from ppl_ige.physics.adroit import build_adroit
    from ppl_ige.planning.local_models import LearnedLocalModels

    t_start = time.perf_counter()
    pen = build_adroit("pen", horizon=args.horizon)
    starts = fresh_starts(pen, args.starts, seed=12345)
    levels = [float(v) for v in args.noise.split(",")]
    rows, readings = [], {}
    with ige.handlers.cache():
        for skill in ADROIT_SKILLS:
            names, tasks = adroit_goal_tasks(pen, skill, horizon=args.horizon)
            for name, task in zip(names, tasks):
                reference = ilqg_reference(pen, task)
                for seed in range(args.seeds):
                    rows.append(
                        learn_and_measure(
                            pen, skill, name, task, seed, args.iterations, args.samples, starts, reference
                        )
                    )
                    print(
                        f"{skill} {name} seed {seed}: clean cost {rows[-1]['clean_costs'][-1]:.2f}, "
                        f"iLQG {rows[-1]['ilqg_cost']:.2f}",
                        flush=True,
                    )
            per_goal = -(-args.demos // len(tasks))
            planner = LearnedLocalModels(
                iterations=args.iterations, samples=args.samples, seed=0, **LEARNER_OPTIONS
            )
            t0 = time.perf_counter()
            demos = ilqg_demonstrations(pen, tasks, per_goal=per_goal, seed=1000)
            reading = goal_reading(pen, tasks, planner, demos, levels, motion_noise="learned", seed=2000)
            readings[skill] = (reading, len(demos))
            print(
                f"{skill}: goal reading of {len(demos)} demonstrations in {time.perf_counter() - t0:.1f} s",
                flush=True,
            )

    lines = [
        f"ADROIT pen, T = {args.horizon} steps of {pen.dt:g} s, {args.iterations} iterations x "
        f"{args.samples} samples, seeds 0..{args.seeds - 1}, {args.starts} fresh starts; "
        f"total {time.perf_counter() - t_start:.0f} s",
        "",
        "| skill | goal | cost of exploring rollouts, initial -> final (mean over seeds) | noise-free "
        "cost, final | iLQG cost | trials to within 10% of iLQG (per seed) | success on fresh starts, "
        "learned / iLQG |",
        "|---|---|---|---|---|---|---|",
    ]
    for skill in ADROIT_SKILLS:
        for name in dict.fromkeys(r["goal"] for r in rows if r["skill"] == skill):
            rs = [r for r in rows if r["skill"] == skill and r["goal"] == name]
            c0 = np.mean([r["sample_costs"][0] for r in rs])
            c1 = np.mean([r["sample_costs"][-1] for r in rs])
            clean = np.mean([r["clean_costs"][-1] for r in rs])
            ref = np.mean([r["ilqg_cost"] for r in rs])
            n10 = ", ".join(
                str(r["trials_to_10pct"]) if r["trials_to_10pct"] is not None else "-" for r in rs
            )
            sl = np.mean([r["success_learned"] for r in rs])
            si = np.mean([r["success_ilqg"] for r in rs])
            lines.append(
                f"| {skill} | {name} | {c0:.2f} -> {c1:.2f} | {clean:.2f} | {ref:.2f} | {n10} | "
                f"{sl:.2f} / {si:.2f} |"
            )
    split = {k: np.mean([r["split"][k] for r in rows]) for k in ("rollouts", "fitting", "lqg")}
    total = sum(split.values())
    lines += [
        "",
        f"Wall time per iteration ({args.samples} rollouts), mean over all runs: {total:.2f} s = rollouts "
        f"{split['rollouts']:.3f} s + fitting {split['fitting']:.3f} s + LQG {split['lqg']:.3f} s; "
        f"iLQG's plan per goal {np.mean([r['ilqg_wall'] for r in rows]):.1f} s.",
        "",
        "| skill | demonstrations | "
        + " | ".join(f"MAP right, noise {1000 * v:g} mm" for v in levels)
        + " |",
        "|---|---|" + "---|" * len(levels),
    ]
    for skill, (res, n) in readings.items():
        cells = [f"{r.rate:.2f} (settles at frame {np.median(r.settled):.0f})" for r in res]
        lines.append(f"| {skill} | {n} | " + " | ".join(cells) + " |")
    lines += ["", "Demonstrations read wrong at the lowest noise, by demonstrated goal:"]
    for skill, (res, n) in readings.items():
        names = adroit_goal_tasks(pen, skill, horizon=args.horizon)[0]
        missed = [names[g] for g, ok in zip(res[0].goals, res[0].map_right) if not ok]
        counts = {g: missed.count(g) for g in dict.fromkeys(missed)}
        lines.append(f"- {skill}: " + (", ".join(f"{g} {c}" for g, c in counts.items()) or "none"))
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(
                "# ADROIT hand: learned local models and goal reading\n\n"
                "`python benchmarks/bench_adroit.py` (module docstring: what is measured and how)\n\n"
                + text
                + "\n"
            )
    if args.plot:
        plot(args.plot, rows, readings, levels)
        print(f"figure: {args.plot}")
    return 0


def plot(path, rows, readings, levels):
    """Learning curves (noise-free cost over iLQG's, against trials) per skill; goal reading against noise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, skill in zip(axes[:2], ("reorient", "twirl")):
        goals = list(dict.fromkeys(r["goal"] for r in rows if r["skill"] == skill))
        for k, name in enumerate(goals):
            rs = [r for r in rows if r["skill"] == skill and r["goal"] == name]
            ratio = np.stack([r["clean_costs"] / r["ilqg_cost"] for r in rs])
            trials = rs[0]["trials"]
            ax.plot(trials, ratio.mean(0), "o-", ms=3, color=f"C{k}", label=name)
            ax.fill_between(trials, ratio.min(0), ratio.max(0), color=f"C{k}", alpha=0.2)
        ax.axhline(1.1, color="k", ls="--", lw=1, label="within 10% of iLQG")
        ax.set_yscale("log")
        ax.set_xlabel("trials (rollouts on the hand)")
        ax.set_ylabel("noise-free cost / iLQG's")
        ax.set_title(f"ADROIT pen: {skill}")
        ax.legend(fontsize=7)
    ax = axes[2]
    for k, (skill, (res, n)) in enumerate(readings.items()):
        ax.plot(
            [1000 * v for v in levels],
            [r.rate for r in res],
            "o-",
            color=f"C{k}",
            label=f"{skill} ({n} demos)",
        )
        chance = 1 / res[0].posterior.shape[1]
        ax.axhline(chance, color=f"C{k}", ls=":", lw=1, label=f"{skill}: chance")
    ax.set_xscale("log")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("sensor noise (mm per coordinate)")
    ax.set_ylabel("final MAP goal right")
    ax.set_title("reading iLQG's demonstrations")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    raise SystemExit(main())
