"""Figures of the parking domain: the lot with its spots and a drive, and P(spot) over frames."""

from __future__ import annotations

import numpy as np

__all__ = ["draw_lot", "plot_posterior", "plot_summary", "SPOT_COLOURS"]

SPOT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
                "tab:olive", "tab:cyan", "tab:gray")


def _colour(k):
    return SPOT_COLOURS[k % len(SPOT_COLOURS)]


def _rectangle(ax, centre, heading, length, width, **kw):
    """A rectangle of ``length`` along ``heading`` and ``width`` across it, centred at ``centre``."""
    from matplotlib.patches import Polygon

    c, s = np.cos(heading), np.sin(heading)
    f, l = np.array([c, s]) * length / 2, np.array([-s, c]) * width / 2
    p = np.asarray(centre[:2])
    ax.add_patch(Polygon([p + f + l, p + f - l, p - f - l, p - f + l], closed=True, **kw))


def draw_lot(ax, scene, highlight=None):
    """The aisle, the spots (numbered, ``highlight`` outlined bold) and the car at its start."""
    from matplotlib.patches import Rectangle

    x0, x1 = scene.aisle_x
    h, ya = scene.aisle_half_width, scene.aisle_y
    ax.add_patch(Rectangle((x0, ya - h), x1 - x0, 2 * h, color="0.85", zorder=0))
    width, depth = scene.spot_size
    for k, (x, y, th) in enumerate(scene.spots):
        bold = highlight is not None and k == highlight
        _rectangle(ax, (x, y), th, depth, width, fill=True, facecolor=_colour(k), alpha=0.25,
                   edgecolor="k" if bold else _colour(k), lw=2.5 if bold else 1.0, zorder=1)
        ax.text(x, y, str(k), ha="center", va="center", fontsize=11, weight="bold" if bold else "normal",
                zorder=3)
    xs, ys, th, _ = scene.car_start
    _rectangle(ax, (xs, ys), th, scene.car.length, scene.car.width, facecolor="0.4", edgecolor="k", zorder=2)
    ax.annotate("", xy=(xs + 2.5 * np.cos(th), ys + 2.5 * np.sin(th)), xytext=(xs, ys),
                arrowprops=dict(arrowstyle="->", lw=1.5), zorder=3)
    ax.set_aspect("equal")
    ax.set_xlim(x0, x1)
    lo = min(ya - h, scene.spots[:, 1].min() - depth) - 0.5
    hi = max(ya + h, scene.spots[:, 1].max() + depth) + 0.5
    ax.set_ylim(lo, hi)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_posterior(ax, probs, true_spot=None, dt=None):
    """P(spot) over frames, one line per spot, the true spot bold."""
    probs = np.asarray(probs)
    t = np.arange(len(probs)) * (1.0 if dt is None else dt)
    for k in range(probs.shape[1]):
        bold = true_spot is not None and k == true_spot
        ax.plot(t, probs[:, k], color=_colour(k), lw=3 if bold else 1.2,
                label=f"spot {k}" + (" (true)" if bold else ""))
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("frame" if dt is None else "time (s)")
    ax.set_ylabel("P(spot | frames so far)")
    ax.legend(fontsize=8, ncol=2, loc="center left")


def plot_summary(scene, probs, true_spot, states=None, observed=None, plans=None, path=None):
    """The lot with the plans to every spot (dashed) and the drive, beside P(spot) over frames."""
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw=dict(width_ratios=[1.5, 1]))
    draw_lot(a, scene, highlight=true_spot)
    if plans is not None:
        X = np.asarray(plans.states)
        for k in range(X.shape[0]):
            a.plot(X[k, :, 0], X[k, :, 1], color=_colour(k), lw=1, ls="--", alpha=0.8)
    if states is not None:
        a.plot(states[:, 0], states[:, 1], color="k", lw=2, label="drive (true centre)")
    if observed is not None:
        a.plot(observed[:, 0], observed[:, 1], ".", color="k", ms=3, alpha=0.6, label="observed centre")
    if states is not None or observed is not None:
        a.legend(fontsize=8, loc="lower right")
    a.set_title(f"parking lot: a drive to spot {true_spot}; dashed: iLQG plans")
    plot_posterior(b, probs, true_spot, dt=scene.body.dt)
    b.set_title("posterior over spots")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
