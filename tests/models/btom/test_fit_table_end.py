"""A subject whose beta lies beyond an end node of the beta table: the fit says so (``p_top``,
``p_bottom``; the summary's "40+" and "<=0.001"), and a subject well inside the table is not
flagged."""

from __future__ import annotations

import numpy as np
import torch

from ppl_ige.models.btom.data.judgments import People
from ppl_ige.models.btom.fit.generative import standardized
from ppl_ige.models.btom.fit.inference_fits import fit_svi
from ppl_ige.models.btom.fit.plots import plot_subject_betas
from ppl_ige.models.btom.fit.ratings import Ratings
from ppl_ige.models.btom.fit.run import FoodTruckFit
from ppl_ige.models.btom.fit.table import BetaTable

from .test_fit import SCENARIOS, btom_predictor, exp1  # noqa: F401  (fixtures)


def _standardized_people(table, betas, log_scale=2.0, seed=0) -> People:
    """Ratings drawn from the default model (standardized predictions, offset 0, scale e^2,
    cutpoints -2.5..2.5) at known betas."""
    gen = torch.Generator().manual_seed(seed)
    cut = torch.linspace(-2.5, 2.5, 6, dtype=torch.float64)
    m = standardized(table, table(torch.tensor(betas, dtype=torch.float64).log()))         # (n, C)
    ratings, start = {}, 0
    for q in table.quantities:
        width = table.n_scenarios * table.n_options[q]
        eta = np.exp(log_scale) * m[:, start:start + width]
        below = torch.sigmoid(cut - eta[..., None])
        edge = torch.zeros_like(below[..., :1])
        probs = torch.diff(torch.cat([edge, below, edge + 1], -1))
        y = torch.multinomial(probs.reshape(-1, 7), 1, generator=gen).reshape(eta.shape) + 1
        ratings[q] = y.double().numpy().reshape(len(betas), table.n_scenarios, table.n_options[q])
        start += width
    return People(experiment=1, ratings=ratings, scenarios=SCENARIOS,
                  options={"desire": ("K", "L", "M"), "belief": ("L", "M", "nothing")},
                  subjects=tuple(f"s{i}" for i in range(len(betas))))


def test_a_beta_beyond_the_table_is_flagged_and_one_inside_is_not(btom_predictor, tmp_path):  # noqa: F811
    """Simulated at beta 0.3, 2000 (the predictions' hard max, far past the table's 40) and 1e-5
    (far below its 0.001, where the standardized predictions' pattern is that of beta -> 0), 8
    scenarios, SVI: the 2000s' and the 1e-5s' 95% intervals run to the table's ends, with P(at the
    end node) 0.65-0.73 and 0.42-0.44 (measured); the 0.3s' end below 1 and touch neither end."""
    table = BetaTable(btom_predictor)
    people = _standardized_people(table, [0.3, 2000.0, 0.3, 2000.0, 1e-5, 1e-5], seed=4)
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
