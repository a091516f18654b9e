"""Pictures for BToM Experiment 2 (food carts): the world with the agent's path, the observer's
posterior over the 6 cart arrangements (Baker et al. 2017, Fig. 5), and how it changes along
the path.

The world is drawn as the model indexes it: the corridor on top (y = 1) and the three
hallways going down to the cart spots 13, 16, 18 (the stimuli draw the middle hallway going
up; the topology is the same).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from .world import LIMBO_ID, CartScenario, CartScene

__all__ = ["draw_world", "plot_arrangements", "plot_online", "plot_scenario"]

_SPOTS = {13: (1, 3), 16: (4, 3), 18: (6, 3)}


def _xy(state_id: int):
    return (state_id - 1) % 6 + 1, (state_id - 1) // 6 + 1


def _offset_path(pts: np.ndarray, gap: float = 0.12) -> np.ndarray:
    """The path with each return leg drawn a little lower than the last, turning in place."""
    out, level, heading = [pts[0]], 0, 0.0
    for a, b in zip(pts[:-1], pts[1:]):
        dx = b[0] - a[0]
        if dx != 0 and heading != 0 and np.sign(dx) != heading:
            level += 1
            out.append(a + [0.0, gap * level])
        heading = np.sign(dx) if dx != 0 else heading
        out.append(b + [0.0, gap * level])
    out = np.array(out)
    out[:, 1] -= gap * level / 2
    return out


def draw_world(ax, scene: CartScene, scenario: CartScenario | None = None, arrangement: str | None = None):
    """The 6x3 grid, walls in grey, cart spots (with carts, if ``arrangement`` such as "CAB"
    names what stands at the left, middle, right spot), and the scenario's path from the
    entry cell (circle) to its last move (arrow head).

    :param ax: the matplotlib axes to draw on.
    :param scenario: the path to draw, if any.
    :param arrangement: the carts at the left, middle and right spot, if any.
    :returns: ``ax``.
    """
    free = set(scene.world.state_ids.tolist())
    for sid in range(1, 19):
        x, y = _xy(sid)
        wall = sid not in free
        ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor="0.35" if wall else "white",
                               edgecolor="0.6", lw=0.8))
    for j, (sid, (x, y)) in enumerate(_SPOTS.items()):
        label = arrangement[j] if arrangement else f"spot {sid}"
        ax.text(x, y + 0.25, label, ha="center", va="center", fontsize=11 if arrangement else 7,
                fontweight="bold" if arrangement else None, color="tab:red")
    if scenario is not None:
        ids = [int(scene.world.state_ids[s]) for s in scenario.states]
        ids = [s for s in ids if s != LIMBO_ID]
        last = scenario.states[-1]
        final = int(scene.world.state_ids[int(scene.world.next_state[last, scenario.actions[-1], 0])])
        pts = np.array([_xy(s) for s in ids + [final]], dtype=float)
        pts = _offset_path(pts)
        ax.plot(pts[:-1, 0], pts[:-1, 1], "-", color="tab:blue", lw=2)
        ax.annotate("", xy=pts[-1], xytext=pts[-2],
                    arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=2))
        ax.plot(*pts[0], "o", color="tab:blue", ms=8)
        moves = " ".join(scenario.action_labels)
        ax.set_title(f"scenario {scenario.id} ({scenario.kind}): {moves}", fontsize=9)
    ax.set_xlim(0.5, 6.5)
    ax.set_ylim(3.5, 0.5)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    return ax


def plot_arrangements(ax, scene: CartScene, probs, reference=None, label="model"):
    """Bars: the posterior over the 6 arrangements (w1..w6); dots: ``reference`` if given.

    :param probs: (6,) the posterior.
    :param reference: (6,) the authors' prediction, or None.
    :returns: ``ax``.
    """
    probs = np.asarray(probs, dtype=float)
    names = [f"{i}\n{a}" for i, a in zip(scene.arrangement_ids, scene.arrangement_labels)]
    ax.bar(range(6), probs, color="tab:blue", alpha=0.8, label=label)
    if reference is not None:
        ax.plot(range(6), np.asarray(reference, dtype=float), "o", color="k", label="authors' BToM")
        ax.legend(fontsize=7)
    ax.set_xticks(range(6))
    ax.set_xticklabels(names, fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("P(arrangement | path)")
    return ax


def plot_online(ax, scene: CartScene, step_probs, action_labels):
    """The posterior over arrangements after each action.

    :param step_probs: (T, 6), row t: actions 0..t seen.
    :param action_labels: T labels for the x axis.
    :returns: ``ax``.
    """
    step_probs = np.asarray(step_probs, dtype=float)
    for j in range(6):
        ax.plot(range(len(step_probs)), step_probs[:, j], marker="o", ms=3,
                label=f"{scene.arrangement_ids[j]} {scene.arrangement_labels[j]}")
    ax.set_xticks(range(len(step_probs)))
    ax.set_xticklabels(action_labels, fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_xlabel("action observed")
    ax.set_ylabel("P(arrangement | actions so far)")
    ax.legend(fontsize=7, ncol=2)
    return ax


def plot_scenario(scene: CartScene, scenario: CartScenario, probs, reference=None):
    """A figure: the path in the world beside the bar chart of the posterior.

    :param probs: (6,) the posterior.
    :param reference: (6,) the authors' prediction, or None.
    :returns: the figure.
    """
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 2.8), gridspec_kw={"width_ratios": [1.2, 1]})
    draw_world(left, scene, scenario)
    plot_arrangements(right, scene, probs, reference)
    fig.tight_layout()
    return fig
