"""Fitting the BToM observer to people's ratings: the exact batched predictions against the
observer's forward algorithm and enumeration, their slopes against finite differences, the
beta table against the exact predictions, the ordinal likelihood against its closed form,
parameter recovery from simulated ratings (SVI and NUTS), the ratings' checks, and the
``fit food-trucks`` command's output and error contract."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch

import ppl_ige as ige
from ppl_ige.models.btom.carts.experiment import run_experiment2
from ppl_ige.models.btom.carts.world import CartScene
from ppl_ige.models.btom.data import load_exp1, load_exp2, load_people
from ppl_ige.models.btom.data.judgments import People
from ppl_ige.models.btom.fit.carts_predictions import CartPredictor
from ppl_ige.models.btom.fit.evaluate import expected_ratings, psis_loo
from ppl_ige.models.btom.fit.hierarchical import Fit, derived, fit_nuts, fit_svi, log_likelihood
from ppl_ige.models.btom.fit.ratings import Ratings
from ppl_ige.models.btom.fit.table import BetaTable
from ppl_ige.models.btom.fit.trucks_predictions import TruckPredictor
from ppl_ige.models.btom.lesions import lesion
from ppl_ige.models.btom.trucks.model import FoodTruckScene, forward_filter, plan_food_trucks
from ppl_ige.models.btom.trucks.world import stimulus_scenario

SCENARIOS = (1, 3, 6, 17, 25, 40, 55, 63)
"""A few Experiment 1 scenarios of all three layouts: the hidden spot seen at once, late or never."""


@pytest.fixture(scope="module")
def exp1():
    data = load_exp1()
    scene = FoodTruckScene.from_data(data)
    return data, scene, [stimulus_scenario(scene.body, data.scenario(i)) for i in SCENARIOS]


@pytest.fixture(scope="module")
def btom_predictor(exp1, plans):
    _, scene, scenarios = exp1
    return TruckPredictor(scene, scenarios, "btom", store=plans)


@pytest.mark.parametrize("model", ("btom", "true-belief", "no-cost"))
def test_truck_predictions_equal_the_forward_filter(exp1, plans, model):
    """At every beta of a batch the predictions are the observer's exact posterior (the
    forward filter, itself held equal to enumeration); the difference is the float32 plan's
    rounding (measured 3.7e-6 over all 78 scenarios)."""
    _, scene, scenarios = exp1
    predictor = TruckPredictor(scene, scenarios, model, store=plans)
    betas = [0.7, 2.5, 9.0]
    out = predictor.predict(betas)
    evidence = predictor.log_evidence(betas)
    with ige.handlers.cache(store=plans), lesion(model, 1):
        plan = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
        for k, b in enumerate(betas):
            for j, s in enumerate(scenarios):
                ref = forward_filter(scene, s, b, plan=plan)
                assert torch.allclose(out["desire"][k, j], ref.desire[-1], atol=2e-5)
                assert torch.allclose(out["belief"][k, j], ref.belief[-1], atol=2e-5)
                assert abs(float(evidence[k, j] - ref.log_evidence[-1])) < 5e-5


def test_truck_slopes_match_finite_differences_and_autograd(btom_predictor):
    betas = torch.tensor([0.4, 1.3, 6.0], dtype=torch.float64)
    values, slopes = btom_predictor.predict_with_slopes(betas)
    h = 1e-5
    up, down = btom_predictor.predict(betas + h), btom_predictor.predict(betas - h)
    for q in values:
        fd = (up[q] - down[q]) / (2 * h)
        assert torch.allclose(slopes[q], fd, atol=1e-7, rtol=1e-5), q
    b = betas[1:2].clone().requires_grad_()
    weights = torch.randn(len(SCENARIOS), 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    (grad,) = torch.autograd.grad((btom_predictor.predict(b)["desire"][0] * weights).sum(), b)
    assert torch.allclose(grad, (slopes["desire"][1] * weights).sum().reshape(1), rtol=1e-9)


def test_the_table_interpolates_the_exact_predictions(btom_predictor):
    """Cubic Hermite in log beta with exact slopes: between nodes within 0.003 of the exact
    predictions (on the 1..7 desire scale; measured 0.0021 over the 73 analysed scenarios, 43
    nodes over 0.001..40)."""
    table = BetaTable(btom_predictor)
    assert torch.allclose(table(table.x), table.values, atol=1e-12)
    mid = (table.x[:-1] + table.x[1:]) / 2
    exact = table.flatten(btom_predictor.predict(mid.exp()))
    assert float((table(mid) - exact).abs().max()) < 0.003
    x = torch.tensor([0.3], dtype=torch.float64, requires_grad=True)
    (g,) = torch.autograd.grad(table(x).sum(), x)
    h = 1e-6
    fd = (table(x.detach() + h).sum() - table(x.detach() - h).sum()) / (2 * h)
    assert abs(float(g) - float(fd)) < 1e-5 * max(1.0, abs(float(fd)))


def test_the_table_continues_smoothly_past_its_ends(btom_predictor):
    """Past the end nodes the table's slope is continuous (no kink for NUTS: the clamped table
    had slope 0 there) and, below beta 0.001, it is the exact predictions' linear-in-beta limit:
    within 1e-3 of them down to beta 1e-6 (measured 5.3e-4 over the 73 scenarios). Just above
    40 (beta 45) within 0.02 (measured 0.013)."""
    table = BetaTable(btom_predictor)
    lo, hi = float(table.x[0]), float(table.x[-1])
    below = torch.tensor([1e-6, 1e-5, 3e-4], dtype=torch.float64).log()
    exact = table.flatten(btom_predictor.predict(below.exp()))
    assert float((table(below) - exact).abs().max()) < 1e-3
    near = torch.tensor([45.0], dtype=torch.float64)
    exact = table.flatten(btom_predictor.predict(near))
    assert float((table(near.log()) - exact).abs().max()) < 0.02
    for end, slope in ((lo, table.slopes[0]), (hi, table.slopes[-1])):
        for side in (-1e-4, 1e-4):
            x = torch.tensor([end + side], dtype=torch.float64, requires_grad=True)
            (g,) = torch.autograd.grad((table(x)[0] * slope).sum(), x)
            assert abs(float(g) - float((slope * slope).sum())) < 1e-3 * float((slope * slope).sum())
    x = torch.tensor([lo - 2.0], dtype=torch.float64, requires_grad=True)
    (g,) = torch.autograd.grad(table(x).sum(), x)
    assert abs(float(g) - float(table.slopes[0].sum()) * np.exp(-2.0)) < 1e-9 + 1e-6 * abs(float(g))


def test_cart_predictions_equal_enumeration(plans):
    data = load_exp2()
    scene = CartScene.from_data(data)
    chosen = [scene.scenario(i) for i in (2, 5, 8, 14)]
    for model in ("btom", "true-belief", "no-cost"):
        predictor = CartPredictor(scene, chosen, model, store=plans)
        ours = predictor.predict([1.5])["world"][0]
        ref = run_experiment2(1.5, model=model, data=data, scenarios=chosen, store=plans)
        theirs = torch.tensor([s["arrangements"] for s in ref.scenarios], dtype=torch.float64)
        assert torch.allclose(ours, theirs, atol=1e-7), model
    betas = torch.tensor([0.5, 3.0], dtype=torch.float64)
    values, slopes = predictor.predict_with_slopes(betas)
    h = 1e-5
    fd = (predictor.predict(betas + h)["world"] - predictor.predict(betas - h)["world"]) / (2 * h)
    assert torch.allclose(slopes["world"], fd, atol=1e-7, rtol=1e-5)


def _simulated_people(table, betas, seed=0, log_scale=2.0, offset=0.0, standardize=False) -> People:
    """Ratings drawn from the ordinal model at known subject betas (offset 0, scale e^2; or each
    subject's ``offset`` and ``log_scale``, (n,) sequences), the predictions in fixed units
    (:data:`CENTRE_SPREAD`) or, with ``standardize``, standardized per beta (the default model)."""
    from ppl_ige.models.btom.fit.generative import standardized
    from ppl_ige.models.btom.fit.ratings import CENTRE_SPREAD

    gen = torch.Generator().manual_seed(seed)
    cut = torch.tensor([-2.5, -1.5, -0.5, 0.5, 1.5, 2.5], dtype=torch.float64)
    ratings = {}
    start = 0
    preds = table(torch.tensor(betas, dtype=torch.float64).log())                      # (n, C)
    if standardize:
        preds = standardized(table, preds)
    for q in table.quantities:
        width = table.n_scenarios * table.n_options[q]
        c, s = (0.0, 1.0) if standardize else CENTRE_SPREAD[q]
        eta = (torch.as_tensor(offset, dtype=torch.float64).reshape(-1, 1)
               + torch.as_tensor(log_scale, dtype=torch.float64).reshape(-1, 1).exp()
               * (preds[:, start:start + width] - c) / s)
        p_le = torch.sigmoid(cut - eta[..., None])
        edges = [torch.zeros_like(eta)[..., None], p_le, torch.ones_like(eta)[..., None]]
        probs = torch.diff(torch.cat(edges, -1))
        y = torch.multinomial(probs.reshape(-1, 7), 1, generator=gen).reshape(eta.shape) + 1
        ratings[q] = y.double().numpy().reshape(len(betas), table.n_scenarios, table.n_options[q])
        start += width
    return People(experiment=1, ratings=ratings, scenarios=SCENARIOS,
                  options={"desire": ("K", "L", "M"), "belief": ("L", "M", "nothing")},
                  subjects=tuple(f"s{i}" for i in range(len(betas))))


def test_ordinal_likelihood_and_expected_rating_match_the_closed_form(btom_predictor):
    table = BetaTable(btom_predictor, nodes=9)
    people = _simulated_people(table, [1.0, 3.0])
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    fit = fit_svi(ratings, table, steps=5, draws=3)
    values = {k: v[0, :1] for k, v in fit.draws.items()}
    ll = log_likelihood(values, ratings, table)[0]
    d = derived(values)

    def standardized(i, col, q):
        """The prediction at subject i's beta standardized over quantity q's columns (numpy)."""
        row = table(d["log_beta"][0, i:i + 1])[0].numpy()
        width = len(SCENARIOS) * 3
        block = row[q * width:(q + 1) * width]
        return (row[col] - block.mean()) / block.std()

    for n in (0, 7, ratings.n - 1):
        i, col, q = int(ratings.subject[n]), int(ratings.column[n]), int(ratings.quantity[n])
        m = standardized(i, col, q)
        eta = d["offset"][0, i, q] + d["log_scale"][0, i, q].exp() * m
        cuts = torch.cat([torch.tensor([-np.inf]), d["cutpoints"][0, q], torch.tensor([np.inf])])
        k = int(ratings.y[n])
        p = torch.sigmoid(cuts[k + 1] - eta) - torch.sigmoid(cuts[k] - eta)
        assert abs(float(ll[n]) - float(p.log())) < 1e-10
    one = Fit("svi", {k: v[:, :1] for k, v in fit.draws.items()}, True)
    e = expected_ratings(one, ratings, table)
    i, col, q = 1, 4, 0
    m = standardized(i, col, q)
    eta = d["offset"][0, i, q] + d["log_scale"][0, i, q].exp() * m
    cuts = torch.cat([torch.tensor([-np.inf]), d["cutpoints"][0, q], torch.tensor([np.inf])])
    probs = torch.sigmoid(cuts[1:] - eta) - torch.sigmoid(cuts[:-1] - eta)
    assert abs(float(e[i, col]) - float((probs * torch.arange(1, 8)).sum())) < 1e-10


@pytest.mark.parametrize("centred", (False, True))
def test_svi_and_nuts_recover_simulated_betas(btom_predictor, centred):
    """Four simulated subjects, betas 0.3 .. 5 (where the predictions still move with beta):
    SVI's and NUTS's posterior means order them as the truth does (Spearman >= 0.8), each true
    beta lies in NUTS's 95% interval for at least 3 of 4, and NUTS has no divergences; with the
    offsets and scales non-centred and centred. The centred form's subjects differ in offset and
    scale (the regime it is for), and it may diverge twice in 120 draws: with 4 subjects the group
    sds' posterior reaches down to 0, where the centred form has its funnel (1 divergence here; 12
    with identical subjects, whose group sds are 0)."""
    from scipy.stats import spearmanr

    table = BetaTable(btom_predictor)
    truth = [0.3, 0.8, 2.0, 5.0]
    differ = dict(offset=[-0.8, 0.3, 0.9, -0.2], log_scale=[1.5, 2.0, 2.5, 1.8]) if centred else {}
    people = _simulated_people(table, truth, seed=1, **differ)
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    svi = fit_svi(ratings, table, steps=400, draws=200, seed=0, centred=centred)
    svi_beta = derived(svi.flat())["log_beta"].exp()
    assert spearmanr(svi_beta.mean(0).numpy(), truth).statistic >= 0.8
    nuts = fit_nuts(ratings, table, warmup=100, samples=60, chains=2, init=svi, seed=0, centred=centred)
    assert nuts.diagnostics["centred"] == centred and set(nuts.draws) >= {"offset_z", "scale_z"}
    beta = derived(nuts.flat())["log_beta"].exp()
    lo, hi = torch.quantile(beta, torch.tensor([0.025, 0.975], dtype=torch.float64), dim=0)
    inside = ((lo <= torch.tensor(truth)) & (torch.tensor(truth) <= hi)).sum()
    assert int(inside) >= 3
    assert spearmanr(beta.mean(0).numpy(), truth).statistic >= 0.8
    assert nuts.diagnostics["divergences"] <= (2 if centred else 0)
    loo = psis_loo(nuts, ratings, table)
    assert loo["n_units"] == len(truth) * len(SCENARIOS) and np.isfinite(loo["elpd"])


def _people(ratings: dict, subjects=("a", "b")) -> People:
    shape = (len(subjects), 2, 3)
    full = {q: np.full(shape, 4.0) for q in ("desire", "belief")}
    for (q, i, j, k), v in ratings.items():
        full[q][i, j, k] = v
    return People(experiment=1, ratings=full, scenarios=(1, 2),
                  options={"desire": ("K", "L", "M"), "belief": ("L", "M", "nothing")}, subjects=subjects)


def test_ratings_refuse_bad_values_and_report_exclusions():
    q = ("desire", "belief")
    with pytest.raises(ValueError, match="rating 8 is not a whole number from 1 to 7"):
        Ratings.from_people(_people({("desire", 1, 0, 2): 8.0}), range(1, 79), q)
    with pytest.raises(ValueError, match="rating 2.5 is not a whole number"):
        Ratings.from_people(_people({("belief", 0, 1, 0): 2.5}), range(1, 79), q)
    with pytest.raises(ValueError, match="scenario 2 is not one of Experiment 1's scenarios"):
        Ratings.from_people(_people({}), [1], q)
    silent = {(qq, 1, j, k): np.nan for qq in q for j in range(2) for k in range(3)}
    r = Ratings.from_people(_people(silent, ("a", "b", "c")), range(1, 79), q)
    assert r.subjects == ("a", "c") and r.excluded["subjects"] == ["b"]
    assert r.n == 2 * 2 * 6


def _write_csv(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["experiment", "scenario", "quantity", "option", "subject", "rating"])
        w.writerows(rows)


def _cli(argv):
    """Run ``ppl-ige fit food-trucks`` through the registry's contract (cli.main)."""
    from ppl_ige.models import cli
    from ppl_ige.models.btom.fit_command import register_fit_food_trucks
    from ppl_ige.models.common import cli_support as support

    def build():
        parser = support._Parser(prog="ppl-ige")
        sub = parser.add_subparsers(dest="command", parser_class=support._Parser)
        fit = sub.add_parser("fit")
        register_fit_food_trucks(fit.add_subparsers(dest="fit_command", parser_class=support._Parser,
                                                    required=True), support.add_command)
        return parser

    original = cli.build_parser
    cli.build_parser = build
    try:
        return cli.main(["fit", "food-trucks"] + argv)
    finally:
        cli.build_parser = original


def _exp2_rows(subjects=4, scenarios=(4, 6, 9)):
    people = load_people(2)
    rows = []
    for j, s in enumerate(people.scenarios):
        if s not in scenarios:
            continue
        for i in range(subjects):
            for k in range(6):
                rows.append([2, s, "world", k + 1, people.subjects[i], int(people.ratings["world"][i, j, k])])
    return rows


def test_command_writes_the_fit_contract(tmp_path, capsys):
    """A lab's subset of Experiment 2 (4 subjects x 3 scenarios) runs as the release does."""
    path, out = tmp_path / "lab.csv", tmp_path / "fit.json"
    _write_csv(path, _exp2_rows())
    assert _cli(["--experiment", "2", "--people", str(path), "--steps", "30", "--folds", "2",
                 "--draws", "100", "--out", str(out), "--seed", "1"]) == 0
    doc = json.loads(out.read_text())
    assert (doc["experiment"], doc["model"], doc["method"]) == (2, "btom", "svi")
    lo, hi = doc["group"]["beta"]["interval"]
    assert lo <= doc["group"]["beta"]["mean"] <= hi
    assert len(doc["subjects"]) == 4
    assert all(set(s["beta"]) == {"mean", "interval", "p_top", "p_bottom"} for s in doc["subjects"].values())
    assert all(0 <= s["beta"][p] <= 1 for s in doc["subjects"].values() for p in ("p_top", "p_bottom"))
    assert -1 <= doc["held_out"]["world"]["r"] <= 1
    assert {"btom", "true-belief", "no-cost"} <= set(doc["comparison"])
    assert all(np.isfinite(c["elpd"]) and c["se"] > 0 for c in doc["comparison"].values())
    assert doc["scenarios"] == [4, 6, 9] and doc["n_ratings"] == 4 * 3 * 6
    assert "held-out r (world)" in capsys.readouterr().out


@pytest.mark.parametrize("case", ["off-scale", "unknown-scenario", "duplicate", "folds"])
def test_command_refuses_bad_input_with_one_line(tmp_path, capsys, case):
    rows = _exp2_rows(subjects=3, scenarios=(4, 6))
    extra = []
    if case == "off-scale":
        rows[5][5] = 11
    elif case == "unknown-scenario":
        rows += [[2, 25, "world", k, subject, 3] for k in range(1, 7) for subject in {r[4] for r in rows}]
    elif case == "duplicate":
        rows.append(list(rows[0]))
    else:
        extra = ["--folds", "5"]
    path, out = tmp_path / "bad.csv", tmp_path / "fit.json"
    _write_csv(path, rows)
    assert _cli(["--experiment", "2", "--people", str(path), "--steps", "10", "--out", str(out)] + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert not out.exists()
    expected = {"off-scale": "not a whole number from 0 to 10", "unknown-scenario": "scenario 25 is not",
                "duplicate": "duplicate row", "folds": "needs 2..3 folds"}[case]
    assert expected in err[0]


def test_the_amplitude_parameterization_is_the_same_model(btom_predictor):
    """``ratings_model(amplitude=True)`` samples v' = v + log r(beta) / sigma_b in place of v:
    at matching values its log joint density equals the standard model's (the shift has unit
    Jacobian), and the SVI draws come back in the standard sites."""
    from pyro import poutine

    from ppl_ige.models.btom.fit.hierarchical import amplitude_shift, ratings_model

    table = BetaTable(btom_predictor, nodes=9)
    people = _simulated_people(table, [0.05, 3.0])
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    centre, spread = ratings.centre_spread()
    fit = fit_svi(ratings, table, steps=5, draws=2, amplitude=True, standardize=False, marginal=False,
                  centred=False)
    assert "scale_z" in fit.draws and "scale_amp" not in fit.draws
    values = {k: v[0, 0] for k, v in fit.draws.items()}
    shifted = dict(values, scale_amp=values["scale_z"] + amplitude_shift(values, table, centre, spread,
                                                                          ratings.quantities))
    del shifted["scale_z"]
    args = (ratings, table, centre, spread)
    plain = poutine.trace(poutine.condition(ratings_model, values)).get_trace(
        *args, standardize=False, marginal=False, centred=False).log_prob_sum()
    amp = poutine.trace(poutine.condition(ratings_model, shifted)).get_trace(
        *args, amplitude=True, centred=False, standardize=False, marginal=False)
    amp = amp.log_prob_sum()
    assert abs(float(plain) - float(amp)) < 1e-8 * abs(float(plain))
    assert float(amplitude_shift(values, table, centre, spread, ratings.quantities).abs().max()) > 0.1


def test_node_weights_are_the_group_normal_rounded_to_the_nodes():
    """P(x_g) is the normal's mass between the midpoints (scipy's CDF or survival differences), the end
    nodes taking the tails; finite with finite slopes (against central differences) far in
    either tail, where the plain differences round to 0."""
    from scipy.stats import norm

    from ppl_ige.models.btom.fit.marginal import node_log_weights

    x = torch.linspace(np.log(0.001), np.log(40.0), 43, dtype=torch.float64)
    edges = np.concatenate([[-np.inf], ((x[1:] + x[:-1]) / 2).numpy(), [np.inf]])
    for mu, sd in ((0.4, 1.1), (-5.0, 0.3), (2.9, 2.5)):
        t = lambda v: torch.tensor(v, dtype=torch.float64)
        got = node_log_weights(x, t(mu), t(sd))
        lo, hi = edges[:-1], edges[1:]
        ref = np.where(lo > mu, norm.sf(lo, mu, sd) - norm.sf(hi, mu, sd),
                       norm.cdf(hi, mu, sd) - norm.cdf(lo, mu, sd))
        big = ref > 1e-12
        assert np.allclose(got.exp().numpy()[big], ref[big], rtol=1e-9, atol=0)
        assert abs(float(torch.logsumexp(got, 0))) < 1e-12
    mu = torch.tensor(3.5, dtype=torch.float64, requires_grad=True)
    sd = torch.tensor(0.15, dtype=torch.float64, requires_grad=True)
    w = torch.linspace(-1, 1, 43, dtype=torch.float64)
    out = node_log_weights(x, mu, sd)
    assert torch.isfinite(out).all() and float(out.detach().min()) < -1000
    (gm, gs) = torch.autograd.grad((out * w).sum(), (mu, sd))
    h = 1e-6
    f = lambda m, s: float((node_log_weights(x, torch.tensor(m, dtype=torch.float64),
                                             torch.tensor(s, dtype=torch.float64)) * w).sum())
    assert abs(float(gm) - (f(3.5 + h, 0.15) - f(3.5 - h, 0.15)) / (2 * h)) < 1e-5 * max(1, abs(float(gm)))
    assert abs(float(gs) - (f(3.5, 0.15 + h) - f(3.5, 0.15 - h)) / (2 * h)) < 1e-5 * max(1, abs(float(gs)))


def test_the_marginal_model_sums_each_subjects_beta_over_the_nodes(btom_predictor):
    """The marginal model's likelihood (the factor "y") against a brute-force sum: at every node,
    every rating's ordered-logistic log-probability (``log_likelihood``, Pyro's OrderedLogistic,
    the table interpolated there) summed per subject, weighted by scipy's normal masses; and its
    draws of beta follow that sum's conditional (total variation < 0.04 over 4000 draws)."""
    from pyro import poutine
    from scipy.special import logsumexp
    from scipy.stats import norm

    from ppl_ige.models.btom.fit.hierarchical import ratings_model, with_beta_draws

    table = BetaTable(btom_predictor, nodes=9)
    people = _simulated_people(table, [0.05, 1.0, 6.0])
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    fit = fit_svi(ratings, table, steps=30, draws=2)
    values = {k: v[0, 0] for k, v in fit.draws.items()}
    centre, spread = ratings.centre_spread()
    trace = poutine.trace(poutine.condition(ratings_model, values)).get_trace(ratings, table, centre, spread,
                                                                               centred=False)
    trace.compute_log_prob()
    got = float(trace.nodes["y"]["log_prob_sum"])
    mu, sd = float(values["beta_mu"]), float(values["beta_sd"])
    x = table.x.numpy()
    edges = np.concatenate([[-np.inf], (x[1:] + x[:-1]) / 2, [np.inf]])
    log_w = np.log(np.diff(norm.cdf(edges, mu, sd)))
    n = len(ratings.subjects)
    per_node = np.zeros((len(x), n))
    for g, xg in enumerate(x):
        at = dict(values, beta_z=torch.full((n,), (xg - mu) / sd, dtype=torch.float64))
        ll = log_likelihood(at, ratings, table)
        per_node[g] = torch.zeros(n, dtype=torch.float64).index_add_(0, ratings.subject, ll).numpy()
    ref = logsumexp(log_w[:, None] + per_node, 0).sum()
    assert abs(got - ref) < 1e-6 * abs(ref)         # the node block is float32 (marginal.node_log_lik)
    posterior = np.exp(log_w[:, None] + per_node - logsumexp(log_w[:, None] + per_node, 0))   # (G, n)
    many = {k: v[None].expand((4000,) + v.shape) for k, v in values.items() if k != "beta_z"}
    drawn = derived(with_beta_draws(many, ratings, table, seed=3))["log_beta"]                # (4000, n)
    index = ((drawn - table.x[0]) / table.h).round().long()
    for i in range(n):
        freq = np.bincount(index[:, i].numpy(), minlength=len(x)) / 4000
        assert 0.5 * np.abs(freq - posterior[:, i]).sum() < 0.04


@pytest.mark.parametrize("centred", ("both", "offset", "scale"))
@pytest.mark.parametrize("marginal", (True, False))
def test_the_centred_model_is_the_same_model(btom_predictor, centred, marginal):
    """``ratings_model(centred=...)`` samples a = sigma_a u and/or log b = mu_b + sigma_b v in place of
    u, v: at matching values its log joint density is the non-centred one's less the change of
    variables' log Jacobian, n sum_q log sigma_{a,q} (offsets) and n sum_q log sigma_{b,q}
    (scales); the draws come back in the standard sites exactly (``to_standard_sites``), and the
    option refuses unknown values and the amplitude form."""
    from pyro import poutine

    from ppl_ige.models.btom.fit.hierarchical import ratings_model, to_standard_sites

    table = BetaTable(btom_predictor, nodes=9)
    people = _simulated_people(table, [0.2, 1.0, 4.0])
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    centre, spread = ratings.centre_spread()
    fit = fit_svi(ratings, table, steps=5, draws=2, marginal=marginal, centred=centred)
    assert {"offset_z", "scale_z"} <= set(fit.draws) and not {"offset", "log_scale"} & set(fit.draws)
    values = {k: v[0, 0] for k, v in fit.draws.items() if not (marginal and k == "beta_z")}
    d = derived(dict(values, beta_z=fit.draws["beta_z"][0, 0]))
    raw = dict(values)
    if centred in ("both", "offset"):
        raw["offset"] = d["offset"]
        del raw["offset_z"]
    if centred in ("both", "scale"):
        raw["log_scale"] = d["log_scale"]
        del raw["scale_z"]
    back = to_standard_sites(raw)
    assert set(back) == set(values)
    for k in values:
        assert torch.allclose(back[k], values[k], rtol=1e-12, atol=1e-12), k
    args = (ratings, table, centre, spread)
    log_joint = lambda v, **kw: float(poutine.trace(poutine.condition(ratings_model, v)).get_trace(
        *args, marginal=marginal, **kw).log_prob_sum())
    plain, moved = log_joint(values, centred=False), log_joint(raw, centred=centred)
    n = len(ratings.subjects)
    jacobian = 0.0
    if centred in ("both", "offset"):
        jacobian += n * float(values["offset_sd"].log().sum())
    if centred in ("both", "scale"):
        jacobian += n * float(values["scale_sd"].log().sum())
    assert abs(jacobian) > 0.1
    assert abs(moved - (plain - jacobian)) < 1e-9 * abs(plain)
    with pytest.raises(ValueError, match="centred must be"):
        fit_svi(ratings, table, steps=1, draws=1, centred="z")
    with pytest.raises(ValueError, match="non-centred"):
        ratings_model(*args, amplitude=True, standardize=False, marginal=False, centred="scale")

