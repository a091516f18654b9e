"""Figures of coordinated reaching: the hands' paths over the table, and intentions over time."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_run"]

OBJECT_COLOURS = ("gold", "tab:red")
ARM_COLOURS = ("tab:blue", "tab:green")


def plot_run(scene, run, path=None):
    """Left: the table from above, both objects, both hands' paths (world frame), switches
    marked, and (thin dashed) each hand as the other arm estimates it from what it sees.
    Right: each arm's belief that the other reaches object 0, the object each arm reaches for,
    and the replanning frames."""
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6), gridspec_kw=dict(width_ratios=[1, 1.3]))
    for k, p in enumerate(scene.objects):
        a.scatter(p[0], p[1], s=400, color=OBJECT_COLOURS[k], edgecolor="k", zorder=3)
        a.text(p[0], p[1], str(k), ha="center", va="center", zorder=4)
    for i in range(2):
        shoulder = scene.to_world(i, scene.body.site_positions(scene.start, "shoulder")[0])
        h = run.hands[i]
        a.plot(h[:, 0], h[:, 1], color=ARM_COLOURS[i], lw=2, label=f"arm {i} hand")
        e = run.estimated_hands[1 - i]
        a.plot(e[:, 0], e[:, 1], color=ARM_COLOURS[i], lw=0.8, ls="--",
               label=f"arm {i} hand, as arm {1 - i} estimates it")
        a.scatter(*shoulder[:2], marker="s", s=80, color=ARM_COLOURS[i], zorder=3)
        a.annotate(f"arm {i}", shoulder[:2], textcoords="offset points", xytext=(6, 6), color=ARM_COLOURS[i])
        for e in run.events:
            if e["arm"] == i:
                a.scatter(*h[e["frame"], :2], marker="x", s=90, color="k", zorder=4)
    a.set_aspect("equal")
    a.set_xlabel("x (m)")
    a.set_ylabel("y (m)")
    a.set_title("hands from above (x: an arm switches object)")
    a.legend(fontsize=8, loc="lower left")
    t = np.arange(len(run.beliefs)) * scene.body.dt
    for i in range(2):
        b.plot(t, run.beliefs[:, i, 0], color=ARM_COLOURS[i], lw=2,
               label=f"arm {i}: P(arm {1 - i} reaches object 0)")
        b.step(t, 1.0 - run.targets[:, 1 - i] + 0.02 * (1 - 2 * i), where="post", color=ARM_COLOURS[1 - i],
               ls=":", lw=1.5, label=f"arm {1 - i} reaches object 0 (1) or 1 (0)")
    for f in run.replans:
        b.axvline(f * scene.body.dt, color="k", lw=0.8, ls="--")
    b.set_ylim(-0.05, 1.05)
    b.set_xlabel("time (s)")
    b.set_ylabel("probability")
    b.set_title("inferred intentions (dashed: a replan to the other object)")
    b.legend(fontsize=7, loc="center right")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
