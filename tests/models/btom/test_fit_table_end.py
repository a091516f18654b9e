"""A subject whose beta lies above the beta table's last node: the fit says so (``p_top``, the
summary's "40+"), and a subject well inside the table is not flagged."""

from __future__ import annotations

from ppl_ige.models.btom.fit.inference_fits import fit_svi
from ppl_ige.models.btom.fit.ratings import Ratings
from ppl_ige.models.btom.fit.run import FoodTruckFit
from ppl_ige.models.btom.fit.table import BetaTable

from .test_fit import _simulated_people, btom_predictor, exp1  # noqa: F401  (fixtures)


def test_a_beta_above_the_table_is_flagged_and_one_inside_is_not(btom_predictor):  # noqa: F811
    """Simulated at beta 0.3 and 2000 (the predictions' hard max, far past the table's 40), 8
    scenarios: the second pair's 95% intervals run up to the table's end (their predictions hardly
    move above beta 3, so the data bound beta only from below) with P(beta >= the last node)
    0.21 and 0.43 (measured); the first pair's intervals end below 1 and never touch it."""
    table = BetaTable(btom_predictor)
    people = _simulated_people(table, [0.3, 2000.0, 0.3, 2000.0], seed=4)
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    fit = fit_svi(ratings, table, steps=400, draws=400, seed=0)
    result = FoodTruckFit(1, "btom", "svi", ratings, {"btom": table}, {"btom": fit}, {}, {}, {})
    betas = result.subject_betas()
    low, high = [betas[f"s{i}"]["p_top"] for i in (0, 2)], [betas[f"s{i}"]["p_top"] for i in (1, 3)]
    assert max(low) < 0.01, betas
    assert min(high) > 0.1, betas
    assert all(betas[f"s{i}"]["interval"][1] >= 0.999 * table.range[1] for i in (1, 3))
    assert all(betas[f"s{i}"]["interval"][1] < 1.0 for i in (0, 2))
