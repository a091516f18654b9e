"""Pictures of the food-truck inferences (Baker et al. 2017, Fig. 6b): the grid, walls, trucks and path beside
bar charts of the inferred desire and initial belief, and their change along the path.

The backend is the caller's: the command line saves files (matplotlib picks Agg without a
display), notebooks show figures inline.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .model import FilterResult, FoodTruckScene
from .world import TRUCKS, WORLDS, Scenario

__all__ = ["draw_grid", "plot_scenario", "plot_online"]

TRUCK_COLOURS = {"K": "#1f77b4", "L": "#ff7f0e", "M": "#2ca02c", "none": "#7f7f7f"}


def draw_grid(ax, scene: FoodTruckScene, scenario: Scenario) -> None:
    """The 15x5 grid with the layout's walls, truck K, the hidden spot's content and the path.

    :param ax: the matplotlib axes to draw on.
    """
    body = scene.body
    nx, ny = body.grid_size
    ax.set_xlim(0.5, nx + 0.5)
    ax.set_ylim(0.5, ny + 0.5)
    ax.set_aspect("equal")
    for x in range(1, nx + 2):
        ax.axvline(x - 0.5, color="0.85", lw=0.6, zorder=0)
    for y in range(1, ny + 2):
        ax.axhline(y - 0.5, color="0.85", lw=0.6, zorder=0)
    for x, y in body.walls[scenario.layout]:
        ax.add_patch(plt.Rectangle((x - 0.5, y - 0.5), 1, 1, color="0.25", zorder=1))
    kx, ky = body.known_spot
    ax.add_patch(plt.Rectangle((kx - 0.45, ky - 0.45), 0.9, 0.9, color=TRUCK_COLOURS["K"], alpha=0.8,
                               zorder=2))
    ax.text(kx, ky, "K", ha="center", va="center", color="white", weight="bold", zorder=3)
    hx, hy = body.hidden_spot
    content = WORLDS[scenario.world]
    ax.add_patch(plt.Rectangle((hx - 0.45, hy - 0.45), 0.9, 0.9, color=TRUCK_COLOURS[content],
                               alpha=0.8 if content != "none" else 0.25, zorder=2))
    ax.text(hx, hy, content if content != "none" else "-", ha="center", va="center", color="white",
            weight="bold", zorder=3)
    xy = np.array([body.xy(c) for c in scenario.cells if c != body.finished], dtype=float)
    ax.plot(xy[:, 0], xy[:, 1], "-", color="crimson", lw=2, zorder=4)
    ax.plot(xy[0, 0], xy[0, 1], "o", color="crimson", ms=9, zorder=5)
    ax.plot(xy[-1, 0], xy[-1, 1], "s" if scenario.cells[-1] == body.finished else ">", color="crimson",
            ms=8, zorder=5)
    ax.set_xticks(range(1, nx + 1))
    ax.set_yticks(range(1, ny + 1))
    ax.tick_params(labelsize=7)


def plot_scenario(scene: FoodTruckScene, scenario: Scenario, result: FilterResult, title: str = "",
                  path: str | None = None, reference: dict | None = None):
    """Fig. 6b: grid and path | desire bars (levels 1..7) | initial-belief bars.

    :param reference: optional {"desire": [3], "belief": [3]} drawn as markers (the authors' model).
    :returns: the figure (saved to ``path`` when given).
    """
    fig = plt.figure(figsize=(11, 3.2))
    grid = fig.add_gridspec(1, 3, width_ratios=[3.2, 1, 1])
    ax = fig.add_subplot(grid[0])
    draw_grid(ax, scene, scenario)
    ax.set_title(title, fontsize=9)
    desire = result.desire[-1].numpy()
    belief = result.belief[-1].numpy()
    ax_d = fig.add_subplot(grid[1])
    ax_d.bar(TRUCKS, desire, color=[TRUCK_COLOURS[t] for t in TRUCKS])
    ax_d.set_ylim(1, 7)
    ax_d.set_title("desire (1..7)", fontsize=9)
    ax_b = fig.add_subplot(grid[2])
    names = ("L", "M", "N")
    ax_b.bar(names, belief, color=[TRUCK_COLOURS[w] for w in WORLDS])
    ax_b.set_ylim(0, 1)
    ax_b.set_title("initial belief", fontsize=9)
    if reference is not None:
        ax_d.plot(TRUCKS, reference["desire"], "kD", ms=5, label="authors")
        ax_b.plot(names, reference["belief"], "kD", ms=5)
        ax_d.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def plot_online(result: FilterResult, title: str = "", path: str | None = None):
    """Posterior mean desire and initial belief after every move.

    :param result: the scenario's posterior (rows: moves seen).
    :param path: save the figure there when given.
    :returns: the figure.
    """
    fig, axes = plt.subplots(1, 2, figsize=(9, 3))
    t = np.arange(1, result.desire.shape[0] + 1)
    panels = ((result.desire, TRUCKS, (1, 7), "desire (1..7)"),
              (result.belief, WORLDS, (0, 1), "initial belief"))
    for ax, (values, names, ylim, ylabel) in zip(axes, panels):
        for k, name in enumerate(names):
            ax.plot(t, values[:, k].numpy(), "-o", ms=3, color=TRUCK_COLOURS[name], label=name)
        ax.set_ylim(*ylim)
        ax.set_xlabel("moves seen")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
