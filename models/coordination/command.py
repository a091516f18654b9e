"""``ppl-ige coordinate-reach``: two arms coordinate which object each reaches for.

Two reaching arms on opposite sides of a table with two objects, both nearer object 0 (the
conflict of the report's Fig. 8a). Each plans with iLQG, infers the other's object online
from its hand (the reaching model, by enumeration), tracks the other's state from the same
hand with the EKF (never seeing its joints) and, when both head for the same object, the arm
with the smaller cost advantage (the other's from its estimated state) replans toward the
other one (receding horizon).
"""

from __future__ import annotations

from ..common.cli_support import CliError, add_command, integer_at_least


def register(subparsers) -> None:
    p = add_command(subparsers, "coordinate-reach",
                    help="two arms infer each other's target and coordinate (the report's Fig. 8a)",
                    doc=__doc__, seed_help="random seed of the noisy reaches",
                    plot_help="write a figure of the paths and the intentions over time (PNG)")
    p.add_argument("--replan-every", type=integer_at_least(1), default=10, metavar="N",
                   help="frames between replanning points (default 10)")
    p.set_defaults(func=run)


def _summary(scene, run):
    n = len(run.intentions)
    lines = [f"two arms, objects 0 and 1 at {scene.objects[:, :2].round(2).tolist()} (x, y); {n} frames "
             f"of {scene.body.dt:.2f} s, replanning every {scene.replan_every}"]
    c = run.initial_costs
    g0, g1 = (int(v) for v in run.targets[0])
    start = f"both reach for object {g0}" if g0 == g1 else f"arm 0 reaches for {g0}, arm 1 for {g1}"
    lines.append(f"start: iLQG costs arm 0 {c[0].round(4).tolist()}, arm 1 {c[1].round(4).tolist()} "
                 f"-> {start}")
    for e in run.events:
        a = e["advantages"]
        lines.append(f"frame {e['frame']:3d}: arm {e['arm']} yields, {e['from']} -> {e['to']} "
                     f"(cost advantage {a[0]:.4f} vs the other's {a[1]:.4f})")
    lines.append("inferred target of the other (arm 0's view, arm 1's view):")
    for f in sorted({0, n // 4, n // 2, 3 * n // 4, n - 1}):
        b = run.beliefs[f]
        lines.append(f"  frame {f:3d}: {run.intentions[f].tolist()}   P(object 0) = "
                     f"{b[0, 0]:.2f}, {b[1, 0]:.2f}")
    e = 1000 * run.estimate_errors
    lines.append(f"estimated hand of the other, error (mm): arm 0's view mean {e[0].mean():.1f} max "
                 f"{e[0].max():.1f}, arm 1's view mean {e[1].mean():.1f} max {e[1].max():.1f}")
    lines.append(f"final targets: arm 0 -> {run.final_targets[0]}, arm 1 -> {run.final_targets[1]}")
    return "\n".join(lines)


def run(args) -> int:
    import sys

    from ..common.cli_support import print_json, save_figure
    from . import model as cr

    scene = cr.CoordinationScene(replan_every=args.replan_every)
    if args.replan_every >= scene.frames:
        raise CliError(f"--replan-every {args.replan_every}: must be below the scene's {scene.frames} frames")
    result = cr.coordinate(scene, seed=args.seed, progress=not args.json and sys.stderr.isatty())
    if args.plot:
        from .plots import plot_run

        save_figure(plot_run, args.plot, scene, result)
    if args.json:
        print_json(result.to_json())
    else:
        print(_summary(scene, result))
        if args.plot:
            print(f"figure: {args.plot}")
    return 0
