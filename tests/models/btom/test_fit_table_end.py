"""A subject whose beta lies beyond an end node of the beta table: the fit says so (``p_top``,
``p_bottom``; the summary's "40+" and "<=0.001"), and a subject well inside the table is not
flagged."""

from __future__ import annotations

from ppl_ige.models.btom.fit.inference_fits import fit_svi
from ppl_ige.models.btom.fit.plots import plot_subject_betas
from ppl_ige.models.btom.fit.ratings import Ratings
from ppl_ige.models.btom.fit.run import FoodTruckFit
from ppl_ige.models.btom.fit.table import BetaTable

from .test_fit import _simulated_people, btom_predictor, exp1  # noqa: F401  (fixtures)


def test_a_beta_beyond_the_table_is_flagged_and_one_inside_is_not(btom_predictor, tmp_path):  # noqa: F811
    """Simulated at beta 0.3, 2000 (the predictions' hard max, far past the table's 40) and 1e-5
    (far below its 0.001, where the standardized predictions' pattern is that of beta -> 0), 8
    scenarios, SVI: the 2000s' and the 1e-5s' 95% intervals run to the table's ends, with P(at the
    end node) 0.65-0.73 and 0.42-0.44 (measured); the 0.3s' end below 1 and touch neither end."""
    table = BetaTable(btom_predictor)
    people = _simulated_people(table, [0.3, 2000.0, 0.3, 2000.0, 1e-5, 1e-5], seed=4, standardize=True)
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    fit = fit_svi(ratings, table, steps=400, draws=400, seed=0)
    result = FoodTruckFit(1, "btom", "svi", ratings, {"btom": table}, {"btom": fit}, {}, {}, {})
    betas = result.subject_betas()
    inside, high, low = ([betas[f"s{i}"] for i in pair] for pair in ((0, 2), (1, 3), (4, 5)))
    assert all(b["p_top"] < 0.01 and b["p_bottom"] < 0.01 and b["interval"][1] < 1.0 for b in inside), betas
    assert all(b["p_top"] > 0.3 and b["interval"][1] >= 0.999 * table.range[1] for b in high), betas
    assert all(b["p_bottom"] > 0.2 and b["interval"][0] <= 1.001 * table.range[0] for b in low), betas
    plot_subject_betas(result, str(tmp_path / "betas.png"))
    assert (tmp_path / "betas.png").stat().st_size > 10_000
