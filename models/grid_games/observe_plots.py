"""The figure of an observer's judgments of a grid-game match: P(blue cooperates) and
P(yellow cooperates) after every move (:func:`~.observe.judgments`).

The function returns the figure, or writes it to ``path`` (the command line uses matplotlib's
Agg backend through ``ppl_ige.models.common.cli_support.save_figure``).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_judgments"]

BLUE, YELLOW = "#1f5fbf", "#d9a400"


def plot_judgments(rows, path=None, round=None, title=None):
    """P(blue cooperates) and P(yellow cooperates) over the moves.

    :param rows: the :class:`~.observe.Judgment` rows (or objects with ``round``, ``move``,
        ``p_blue``, ``p_yellow``), in play order.
    :param path: write the figure here and close it (default: return it).
    :param round: one round's moves only (from 0), or None: every round, boundaries marked.
    :param title: the axes' title (default: a description of what is shown).
    :returns: the figure, or None when written to ``path``.
    :raises ValueError: for no rows, or a round that has none.
    """
    rows = list(rows)
    if round is not None:
        rows = [r for r in rows if r.round == round]
    if not rows:
        raise ValueError("plot_judgments: no moves to plot" + ("" if round is None else f" in round {round}"))
    blue = np.array([r.p_blue for r in rows])
    yellow = np.array([r.p_yellow for r in rows])
    fig, ax = plt.subplots(figsize=(max(6.0, min(16.0, 0.12 * len(rows) + 4)), 3.5))
    if round is not None:
        x = np.array([r.move + 1 for r in rows])
        ax.set_xlabel(f"move of round {round}")
    else:
        x = np.arange(1, len(rows) + 1)
        ax.set_xlabel("move (all rounds; dotted lines: round boundaries)")
        starts = [i for i in range(1, len(rows)) if rows[i].round != rows[i - 1].round]
        for i in starts:
            ax.axvline(i + 0.5, color="0.6", lw=0.8, ls=":")
    ax.plot(x, blue, "-o", color=BLUE, ms=3, label="P(blue cooperates)")
    ax.plot(x, yellow, "-s", color=YELLOW, ms=3, label="P(yellow cooperates)")
    ax.axhline(0.5, color="0.8", lw=0.8)
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlim(0.5, x.max() + 0.5)
    ax.set_ylabel("P(cooperates)")
    ax.set_title(title or ("observer's judgments, " + ("all rounds" if round is None else f"round {round}")))
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    if path is None:
        return fig
    try:
        fig.savefig(path, dpi=100)
    finally:
        plt.close(fig)
    return None
