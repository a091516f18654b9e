"""Pictures of models against people's judgments (:class:`.people.comparison.PeopleComparison`):
Baker et al. 2017, the scatter plots and bar charts of Experiments 1 and 2.

- :func:`plot_scatter`: each model's predictions against people's mean judgments, one panel per
  (model, quantity), with the least-squares line and the panel's r and 95% interval.
- :func:`plot_group_bars`: people's and chosen models' mean judgments side by side, per group of
  scenarios (Experiment 1's seven groups) or per scenario (Experiment 2), people's bars with the
  bootstrap spread of that mean (subjects resampled) as error bar.

Figures are made with :class:`matplotlib.figure.Figure` (no pyplot state), so they work without a
display; ``path`` saves them.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

__all__ = ["plot_scatter", "plot_group_bars"]

OPTION_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")
PEOPLE_COLOUR = "0.45"
MODEL_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
EXP2_COLUMNS = 4


def _scale(comparison, quantity: str) -> tuple[float, float]:
    """The judgment scale: Experiment 1's desires 1..7, distributions 0..1."""
    return (1.0, 7.0) if comparison.experiment == 1 and quantity == "desire" else (0.0, 1.0)


def _axis_label(comparison, quantity: str) -> str:
    return "rating (1..7)" if _scale(comparison, quantity) == (1.0, 7.0) else "probability"


def _save(fig: Figure, path) -> None:
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")


def plot_scatter(comparison, path=None) -> Figure:
    """Each model's predictions (x) against people's mean judgments (y).

    One row per model (``comparison.models``), one column per quantity; a panel holds one point
    per (scenario, option), S x options of them, coloured by option, in the row-major order of
    the (S, options) arrays ``comparison.predictions[model][quantity]`` and
    ``comparison.people_means[quantity]``; a least-squares line; the title gives r and its 95%
    interval from ``comparison.stats``.

    :param comparison: a :class:`.people.comparison.PeopleComparison`.
    :param path: where to save the figure (PNG etc.), or None.
    :returns: the figure, len(models) x len(quantities) axes.
    """
    models, quantities = comparison.models, comparison.quantities
    fig = Figure(figsize=(4.2 * len(quantities), 3.6 * len(models)), layout="constrained")
    axes = fig.subplots(len(models), len(quantities), squeeze=False)
    for i, model in enumerate(models):
        for j, quantity in enumerate(quantities):
            ax = axes[i, j]
            x = np.asarray(comparison.predictions[model][quantity], dtype=float)
            y = np.asarray(comparison.people_means[quantity], dtype=float)
            if x.shape != y.shape:
                raise ValueError(f"{model} {quantity} predictions have shape {x.shape}, "
                                 f"people's means {y.shape}")
            options = comparison.people.options[quantity]
            colours = [OPTION_COLOURS[k % len(OPTION_COLOURS)] for k in range(x.shape[1])]
            ax.scatter(x.ravel(), y.ravel(), c=np.tile(colours, x.shape[0]), s=18, alpha=0.8,
                       edgecolors="none")
            ok = np.isfinite(x.ravel()) & np.isfinite(y.ravel())
            if ok.sum() >= 2 and np.ptp(x.ravel()[ok]) > 0:
                slope, intercept = np.polyfit(x.ravel()[ok], y.ravel()[ok], 1)
                xs = np.array([x.ravel()[ok].min(), x.ravel()[ok].max()])
                ax.plot(xs, slope * xs + intercept, color="k", lw=1)
            stats = comparison.stats[model][quantity]
            interval = "" if stats["ci"] is None else " [{:.2f}, {:.2f}]".format(*stats["ci"])
            ax.set_title(f"{model} — {quantity}: r = {stats['r']:.2f}{interval}", fontsize=9)
            ax.set_xlabel(f"model ({_axis_label(comparison, quantity)})")
            ax.set_ylabel(f"people ({_axis_label(comparison, quantity)})")
            handles = [Line2D([], [], marker="o", ls="", color=colours[k], label=str(name))
                       for k, name in enumerate(options)]
            ax.legend(handles=handles, fontsize=7, loc="best")
    _save(fig, path)
    return fig


def _group_means(comparison, quantity: str, group, model: str | None, index: dict):
    """The mean over a group's scenarios: (options,), and for people the std over the bootstrap
    replicates of that mean, (options,) (None for a model)."""
    rows = [index[s] for s in group]
    if model is None:
        mean = np.asarray(comparison.people_means[quantity], dtype=float)[rows].mean(axis=0)
        boot = np.asarray(comparison.people_boot[quantity], dtype=float)[:, rows].mean(axis=1)
        return mean, (boot.std(axis=0) if len(boot) else None)
    return np.asarray(comparison.predictions[model][quantity], dtype=float)[rows].mean(axis=0), None


def plot_group_bars(comparison, models=("btom",), path=None) -> Figure:
    """People's and models' mean judgments, bars per option.

    Experiment 1 (``comparison.groups`` set): per quantity a row of one panel per group (seven),
    each bar the mean over the group's scenarios of ``people_means[quantity]`` (S, options) or of
    ``predictions[model][quantity]`` (S, options). Experiment 2 (``groups`` None): one panel per
    scenario, S of them in a grid of four columns per quantity. In each panel the bars of people
    (first, with error bar = the std over the (n_boot, S, options) ``people_boot[quantity]``
    replicates of the same mean; none without replicates) and of each chosen model stand side by
    side per option; one legend for the figure.

    :param comparison: a :class:`.people.comparison.PeopleComparison`.
    :param models: the models shown beside people (names in ``comparison.predictions``).
    :param path: where to save the figure, or None.
    :returns: the figure.
    :raises ValueError: a model not in ``comparison.predictions``, or a group scenario that was
        not analysed.
    """
    models = (models,) if isinstance(models, str) else tuple(models)
    for model in models:
        if model not in comparison.predictions:
            raise ValueError(f"no model {model!r} in this comparison (it has "
                             f"{', '.join(comparison.predictions)})")
    index = {s: i for i, s in enumerate(comparison.scenarios)}
    if comparison.groups is not None:
        groups = tuple(tuple(g) for g in comparison.groups)
        titles = [f"group {k + 1} (n = {len(g)})" for k, g in enumerate(groups)]
        columns = len(groups)
    else:
        groups = tuple((s,) for s in comparison.scenarios)
        titles = [f"scenario {s}" for s in comparison.scenarios]
        columns = min(EXP2_COLUMNS, len(groups))
    missing = [s for g in groups for s in g if s not in index]
    if missing:
        raise ValueError(f"scenario {missing[0]} of a group is not among the analysed scenarios")
    rows_per_quantity = math.ceil(len(groups) / columns)
    quantities = comparison.quantities
    fig = Figure(figsize=(2.3 * columns, 2.4 * rows_per_quantity * len(quantities) + 0.4),
                 layout="constrained")
    axes = fig.subplots(rows_per_quantity * len(quantities), columns, squeeze=False)
    series = (None,) + models
    width = 0.8 / len(series)
    colours = [PEOPLE_COLOUR] + [MODEL_COLOURS[k % len(MODEL_COLOURS)] for k in range(len(models))]
    for qi, quantity in enumerate(quantities):
        options = comparison.people.options[quantity]
        x = np.arange(len(options))
        lo, hi = _scale(comparison, quantity)
        for g, (group, title) in enumerate(zip(groups, titles)):
            ax = axes[qi * rows_per_quantity + g // columns, g % columns]
            top = hi
            for k, model in enumerate(series):
                mean, err = _group_means(comparison, quantity, group, model, index)
                ax.bar(x + (k - (len(series) - 1) / 2) * width, mean, width, yerr=err, capsize=2,
                       color=colours[k], label="people" if model is None else model,
                       error_kw={"lw": 0.8})
                top = max(top, float(np.nanmax(mean + (0 if err is None else err))))
            ax.set_xticks(x, [str(o) for o in options], fontsize=7)
            ax.set_ylim(lo, top)
            ax.tick_params(axis="y", labelsize=7)
            ax.set_title(title, fontsize=8)
            if g % columns == 0:
                ax.set_ylabel(f"{quantity} ({_axis_label(comparison, quantity)})", fontsize=8)
        for g in range(len(groups), rows_per_quantity * columns):
            axes[qi * rows_per_quantity + g // columns, g % columns].set_axis_off()
    handles = [Patch(color=c, label="people" if m is None else m) for m, c in zip(series, colours)]
    fig.legend(handles=handles, loc="outside upper center", ncol=len(handles), fontsize=8)
    _save(fig, path)
    return fig
