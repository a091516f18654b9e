"""The pictures of models against people (:mod:`ppl_ige.models.btom.people.plots`) on small
synthetic comparisons: what each panel draws is the data it should draw."""

import numpy as np
import pytest
from matplotlib.container import BarContainer
from matplotlib.figure import Figure

from ppl_ige.models.btom.data.judgments import OPTION_NAMES, People
from ppl_ige.models.btom.people.against import bootstrap_summaries
from ppl_ige.models.btom.people.comparison import EXP1_GROUPS, PeopleComparison
from ppl_ige.models.btom.people.plots import plot_group_bars, plot_scatter

N_BOOT = 50
MODELS = ("btom", "no-cost")


def _comparison(experiment: int, seed: int = 0) -> PeopleComparison:
    rng = np.random.default_rng(seed)
    if experiment == 1:
        n_subjects, n_scenarios, low, high = 4, 78, 1, 7
        scenarios = tuple(s for s in range(1, 79) if s not in (11, 12, 22, 71, 72))
    else:
        n_subjects, n_scenarios, low, high = 5, 19, 0, 10
        scenarios = tuple(range(1, 20))
    options = dict(OPTION_NAMES[experiment])
    ratings = {q: rng.integers(low, high + 1, size=(n_subjects, n_scenarios, len(o))).astype(float)
               for q, o in options.items()}
    people = People(experiment=experiment, ratings=ratings, scenarios=tuple(range(1, n_scenarios + 1)),
                    options=options, subjects=tuple(str(s) for s in range(1, n_subjects + 1)))
    quantities = tuple(options)
    means, boots = {}, {}
    for q in quantities:
        means[q], boots[q] = bootstrap_summaries(people, q, scenarios, N_BOOT, seed)
    predictions, stats = {}, {}
    for m, model in enumerate(MODELS):
        predictions[model], stats[model] = {}, {}
        for q in quantities:
            raw = rng.random((len(scenarios), len(options[q])))
            if experiment == 1 and q == "desire":
                predictions[model][q] = 1 + 6 * raw
            else:
                predictions[model][q] = raw / raw.sum(axis=1, keepdims=True)
            stats[model][q] = {"r": 0.9 - 0.1 * m, "ci": (0.85 - 0.1 * m, 0.94 - 0.1 * m), "best_beta": 2.0,
                               "best_beta_ci": (1.0, 3.0), "r_by_beta": {2.0: 0.9}}
    return PeopleComparison(experiment=experiment, people=people, scenarios=scenarios, quantities=quantities,
                            predictions=predictions, people_means=means, people_boot=boots, stats=stats,
                            betas={m: 2.0 for m in MODELS}, groups=EXP1_GROUPS if experiment == 1 else None)


@pytest.fixture(scope="module")
def exp1() -> PeopleComparison:
    return _comparison(1)


@pytest.fixture(scope="module")
def exp2() -> PeopleComparison:
    return _comparison(2, seed=1)


def _bars(ax) -> dict:
    """label -> BarContainer of one panel."""
    return {c.get_label(): c for c in ax.containers if isinstance(c, BarContainer)}


def _error_half_lengths(container: BarContainer) -> np.ndarray:
    segments = container.errorbar.lines[2][0].get_segments()
    return np.array([abs(s[1][1] - s[0][1]) / 2 for s in segments])


def _brute_group_mean(array, scenarios, group) -> np.ndarray:
    total = np.zeros(array.shape[-1])
    for s in group:
        total = total + array[scenarios.index(s)]
    return total / len(group)


@pytest.mark.parametrize("which", [1, 2])
def test_scatter_points_are_predictions_against_people(which, exp1, exp2, tmp_path):
    comparison = exp1 if which == 1 else exp2
    path = tmp_path / "scatter.png"
    fig = plot_scatter(comparison, path=path)
    assert isinstance(fig, Figure)
    assert path.is_file() and path.stat().st_size > 0
    assert len(fig.axes) == len(comparison.models) * len(comparison.quantities)
    axes = np.array(fig.axes).reshape(len(comparison.models), len(comparison.quantities))
    for i, model in enumerate(comparison.models):
        for j, q in enumerate(comparison.quantities):
            ax = axes[i, j]
            (points,) = ax.collections
            offsets = np.asarray(points.get_offsets())
            n_options = len(comparison.people.options[q])
            assert offsets.shape == (len(comparison.scenarios) * n_options, 2)
            np.testing.assert_allclose(offsets[:, 0], comparison.predictions[model][q].ravel())
            np.testing.assert_allclose(offsets[:, 1], comparison.people_means[q].ravel())
            colours = points.get_facecolors()
            assert len({tuple(c) for c in colours}) == n_options
            stats = comparison.stats[model][q]
            assert ax.get_title() == (f"{model} — {q}: r = {stats['r']:.2f} "
                                      f"[{stats['ci'][0]:.2f}, {stats['ci'][1]:.2f}]")
            legend = [t.get_text() for t in ax.get_legend().get_texts()]
            assert legend == list(comparison.people.options[q])
            (line,) = ax.lines
            slope, intercept = np.polyfit(offsets[:, 0], offsets[:, 1], 1)
            xs, ys = line.get_data()
            np.testing.assert_allclose(ys, slope * np.asarray(xs) + intercept)
            assert ax.get_xlabel() and ax.get_ylabel()


def test_exp1_group_bars_are_group_means(exp1, tmp_path):
    path = tmp_path / "bars.png"
    fig = plot_group_bars(exp1, models=MODELS, path=path)
    assert path.is_file() and path.stat().st_size > 0
    assert len(fig.axes) == len(exp1.quantities) * len(EXP1_GROUPS)
    axes = np.array(fig.axes).reshape(len(exp1.quantities), len(EXP1_GROUPS))
    scenarios = list(exp1.scenarios)
    for qi, q in enumerate(exp1.quantities):
        for g, group in enumerate(EXP1_GROUPS):
            bars = _bars(axes[qi, g])
            assert list(bars) == ["people", *MODELS]
            people = [b.get_height() for b in bars["people"]]
            np.testing.assert_allclose(people, _brute_group_mean(exp1.people_means[q], scenarios, group))
            for model in MODELS:
                heights = [b.get_height() for b in bars[model]]
                np.testing.assert_allclose(heights,
                                           _brute_group_mean(exp1.predictions[model][q], scenarios, group))
                assert bars[model].errorbar is None
            boot_means = np.array([_brute_group_mean(rep, scenarios, group) for rep in exp1.people_boot[q]])
            np.testing.assert_allclose(_error_half_lengths(bars["people"]), boot_means.std(axis=0))
            assert (boot_means.std(axis=0) > 0).all()
    assert len(fig.legends) == 1
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["people", *MODELS]


def test_exp2_bars_one_panel_per_scenario(exp2):
    fig = plot_group_bars(exp2, models=("no-cost",))
    visible = [ax for ax in fig.axes if ax.axison]
    assert len(visible) == len(exp2.scenarios)
    scenarios = list(exp2.scenarios)
    for ax, s in zip(visible, scenarios):
        assert ax.get_title() == f"scenario {s}"
        bars = _bars(ax)
        assert list(bars) == ["people", "no-cost"]
        row = scenarios.index(s)
        np.testing.assert_allclose([b.get_height() for b in bars["people"]], exp2.people_means["world"][row])
        np.testing.assert_allclose([b.get_height() for b in bars["no-cost"]],
                                   exp2.predictions["no-cost"]["world"][row])
        np.testing.assert_allclose(_error_half_lengths(bars["people"]),
                                   exp2.people_boot["world"][:, row].std(axis=0))
        assert [t.get_text() for t in ax.get_xticklabels()] == list(OPTION_NAMES[2]["world"])


def test_bars_default_model_is_btom(exp1):
    fig = plot_group_bars(exp1)
    assert list(_bars(fig.axes[0])) == ["people", "btom"]


def test_unknown_model_raises(exp1):
    with pytest.raises(ValueError, match="no model 'heuristic'"):
        plot_group_bars(exp1, models=("btom", "heuristic"))
