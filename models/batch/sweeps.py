"""The items of ``ppl-ige sweep``: a model over a grid of betas (BToM food trucks) or of seeds
(grid games), one item per setting, each a call of a module-level work function.

* Food trucks (Baker, Jara-Ettinger, Saxe & Tenenbaum 2017): an item is (model, beta) of one
  experiment. The model's plan is a :class:`ppl_ige.parallel.Shared` value, the plan cache store
  of that (experiment, model) computed once per run (:func:`plan_food_trucks_store`); the item
  (:func:`food_truck_item`) infers every scenario at its beta from that store and returns, per
  quantity people rated (Experiment 1: desire and belief; Experiment 2: the six cart
  arrangements, "world"), Pearson r with people's judgments over the analysed scenarios, its
  95% bootstrap interval over subjects, and r with the authors' reference predictions.
* Grid games (Kleiman-Weiner, Ho, Austerweil, Littman & Tenenbaum 2016): an item is (game,
  seed index). The game's :class:`~ppl_ige.models.grid_games.PolicyTables` are the shared
  value (:func:`policy_tables`); the item (:func:`grid_game_item`) plays one match seeded by
  the item's seed, so ``ppl-ige grid-game GAME --seed MATCH_SEED`` replays it.

The parsers (:func:`parse_betas`, :func:`parse_seeds`, :func:`parse_names`) read the grids of
the command line and raise one-line ``ValueError`` s.
"""

from __future__ import annotations

import math
from functools import lru_cache

__all__ = ["MAX_ITEMS", "parse_betas", "parse_seeds", "parse_names", "beta_key", "plan_food_trucks_store",
           "food_truck_item", "food_truck_columns", "policy_tables", "grid_game_item", "GRID_GAME_COLUMNS"]

MAX_ITEMS = 100_000
"""The most values a grid of betas or seeds may have (a typo like ``0.001:1000:0.001`` is refused)."""

GRID_TOLERANCE = 1e-9
"""STOP is on a START:STOP:STEP grid when (STOP - START) / STEP is this close to an integer."""


def _positive_beta(text: str) -> float:
    """One beta: a finite number in (0, :data:`~ppl_ige.models.btom.command.MAX_BETA`]."""
    from ppl_ige.models.btom.command import MAX_BETA

    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{text.strip()!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"every beta must be a finite number > 0, got {text.strip()!r}")
    if value > MAX_BETA:
        raise ValueError(f"every beta must be at most {MAX_BETA:g}, got {text.strip()!r} (beyond it the "
                         "agent's softmax is already a hard max, and larger values overflow)")
    return value


def beta_key(beta: float) -> str:
    """How a beta is written in an item's key: 12 significant digits (``2.5``, ``0.75``)."""
    return format(beta, ".12g")


def _beta_range(text: str) -> list[float]:
    """The betas START, START+STEP, ... up to STOP (inclusive when it is on the grid)."""
    first, last, by = text.split(":")
    start, stop = _positive_beta(first), _positive_beta(last)
    try:
        step = float(by)
    except ValueError:
        raise ValueError(f"STEP {by.strip()[:20]!r} of START:STOP:STEP is not a number") from None
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"STEP must be a finite number > 0 in START:STOP:STEP (the betas' spacing), got "
                         f"{by.strip()[:20]!r}: e.g. {first.strip()[:12]}:{last.strip()[:12]}:0.5")
    if stop < start:
        raise ValueError(f"STOP must be >= START in START:STOP:STEP, got {text!r}")
    steps = (stop - start) / step
    n = round(steps) if abs(steps - round(steps)) <= GRID_TOLERANCE else math.floor(steps)
    if n + 1 > MAX_ITEMS:
        raise ValueError(f"{text!r} has {n + 1} betas; at most {MAX_ITEMS}")
    return [round(start + k * step, 12) for k in range(n + 1)]


def parse_betas(text: str) -> list[float]:
    """A grid of betas: a list ``1,2.5,4`` or a range ``START:STOP:STEP`` (``0.5:10:0.5``).

    :param text: the command line's ``--beta``.
    :returns: the betas, in order; a range includes STOP when it lies on the grid (within
        :data:`GRID_TOLERANCE` steps).
    :raises ValueError: (one line) not a list or range of finite numbers > 0, a range with
        STOP < START, two betas with the same key (:func:`beta_key`), or more than
        :data:`MAX_ITEMS` betas.
    """
    text = text.strip()
    if text.count(":") == 2:
        betas = _beta_range(text)
    elif ":" in text:
        raise ValueError(f"a range of betas is START:STOP:STEP, got {text!r}")
    else:
        parts = text.split(",")
        if any(not p.strip() for p in parts):
            raise ValueError(f"a list of betas is comma-separated numbers like 1,2.5,4, got {text!r}")
        betas = [_positive_beta(p) for p in parts]
    keys = [beta_key(b) for b in betas]
    repeated = next((k for i, k in enumerate(keys) if k in keys[:i]), None)
    if repeated is not None:
        raise ValueError(f"beta {repeated} is given twice")
    return betas


def _seed(text: str) -> int:
    """One seed: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"{text.strip()!r} is not an integer") from None
    if value < 0:
        raise ValueError(f"seeds must be integers >= 0, got {value}")
    return value


def parse_seeds(text: str) -> list[int]:
    """A set of seeds: a range ``0:N`` (the N seeds 0..N-1; ``A:B`` is A..B-1, as Python's
    ``range``) or a list ``0,3,7``.

    :param text: the command line's ``--seeds``.
    :returns: the seeds, in order.
    :raises ValueError: (one line) not integers >= 0, an empty range, a repeated seed, or more
        than :data:`MAX_ITEMS` seeds.
    """
    text = text.strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 2:
            raise ValueError(f"a range of seeds is A:B (the seeds A..B-1), got {text!r}")
        first, end = (_seed(p) for p in parts)
        if end <= first:
            raise ValueError(f"the range {text!r} holds no seed (A:B is A..B-1; B must be > A)")
        if end - first > MAX_ITEMS:
            raise ValueError(f"{text[:40]!r} has {end - first} seeds; at most {MAX_ITEMS}")
        seeds = list(range(first, end))
    else:
        parts = text.split(",")
        if len(parts) > MAX_ITEMS:
            raise ValueError(f"the list has {len(parts)} seeds; at most {MAX_ITEMS}")
        if any(not p.strip() for p in parts):
            raise ValueError(f"a list of seeds is comma-separated integers like 0,3,7, got {text[:80]!r}")
        seeds = [_seed(p) for p in parts]
    seen = set()
    for s in seeds:
        if s in seen:
            raise ValueError(f"seed {s} is given twice")
        seen.add(s)
    return seeds


def parse_names(text: str, known, what: str, everything: str | None = None) -> list[str]:
    """A comma list of names, each one of ``known`` (or ``everything`` for all of them).

    :param text: e.g. ``btom,no-cost`` or ``A,C``.
    :param known: the names allowed, in their order.
    :param what: what they name, for the message ("model", "game").
    :param everything: the word meaning all of ``known`` (e.g. "all"), or None.
    :returns: the names, in the order given.
    :raises ValueError: (one line) an unknown, repeated or empty name.
    """
    known = tuple(known)
    if everything is not None and text.strip() == everything:
        return list(known)
    names = [n.strip() for n in text.split(",")]
    allowed = ", ".join(known) + (f" (or {everything})" if everything else "")
    for i, name in enumerate(names):
        if name not in known:
            raise ValueError(f"unknown {what} {name!r}; expected one of {allowed}")
        if name in names[:i]:
            raise ValueError(f"{what} {name!r} is given twice")
    return names


@lru_cache(maxsize=4)
def experiment_inputs(experiment: int, data_dir: str):
    """An experiment's data, people's judgments and analysed scenarios, read once per process.

    :param experiment: 1 (food trucks) or 2 (food carts).
    :param data_dir: the BToM data directory.
    :returns: ``(data, people, scenarios)``: :class:`~ppl_ige.models.btom.data.Exp1Data` or
        ``Exp2Data``, :class:`~ppl_ige.models.btom.data.judgments.People`, the analysed scenario numbers.
    :raises DataNotFound: a file is missing.
    :raises ValueError: a file is not in its format.
    """
    from ppl_ige.models.btom import data as btom_data
    from ppl_ige.models.btom.people.against import analysed_scenarios

    loader = btom_data.load_exp1 if experiment == 1 else btom_data.load_exp2
    people = btom_data.load_people(experiment, data_dir)
    return loader(data_dir), people, tuple(analysed_scenarios(people))


def plan_food_trucks_store(experiment: int, model: str, data_dir: str) -> dict:
    """The plan cache store of one model of one experiment: what its runs at any beta reuse.

    The plan is the one :func:`~ppl_ige.models.btom.trucks.experiment.run_experiment1`
    (:func:`~ppl_ige.models.btom.carts.experiment.run_experiment2`) computes, under the
    model's lesion and ``ige.handlers.cache(store=...)``, so those runs given this store find
    it there (a cache hit) and plan nothing.

    :param experiment: 1 or 2.
    :param model: one of :data:`ppl_ige.models.btom.people.comparison.MODELS`.
    :param data_dir: the BToM data directory.
    :returns: the store, a dict fingerprint -> plan.
    """
    import ppl_ige as ige
    from ppl_ige.models.btom.lesions import lesion

    data, _, _ = experiment_inputs(experiment, data_dir)
    store: dict = {}
    with ige.handlers.cache(store=store), lesion(model, experiment):
        if experiment == 1:
            from ppl_ige.models.btom.trucks.model import FoodTruckScene, plan_food_trucks

            scene = FoodTruckScene.from_data(data)
            ige.plan(scene.body, scene.task, planner=plan_food_trucks)
        else:
            from ppl_ige.models.btom.carts.world import CartScene

            scene = CartScene.from_data(data)
            ige.plan(scene.world, scene.task)
    return store


def _run_at_beta(experiment: int, model: str, beta: float, data, plans: dict):
    """The model's predictions at one beta in people's scenario order (as
    :func:`~ppl_ige.models.btom.people.comparison.model_predictions` gives them), and the
    run's correlation with the authors' reference predictions (None where they have none).

    :returns: ``(quantity -> (scenarios, options) array, correlation dict or None)``.
    """
    from ppl_ige.models.btom.people.comparison import predictions_in_people_order

    if experiment == 1:
        from ppl_ige.models.btom.trucks.experiment import run_experiment1 as run
    else:
        from ppl_ige.models.btom.carts.experiment import run_experiment2 as run
    result = run(beta, model=model, data=data, store=plans)
    return predictions_in_people_order(experiment, result, data), result.correlation


REFERENCE_KEY = {"desire": "desire", "belief": "belief", "world": "arrangements"}
"""A quantity people rated -> its key in the run's correlation with the reference predictions."""


def food_truck_item(experiment: int, model: str, beta: float, data_dir: str, plans: dict, *, seed: int,
                    n_boot: int) -> dict:
    """One model at one beta against people (Baker et al. 2017).

    :param experiment: 1 or 2.
    :param model: one of :data:`~ppl_ige.models.btom.people.comparison.MODELS`.
    :param beta: the agent's softmax inverse temperature, > 0.
    :param data_dir: the BToM data directory (read once per process).
    :param plans: :func:`plan_food_trucks_store` of this experiment and model.
    :param seed: the seed of the bootstrap resamples of the subjects.
    :param n_boot: bootstrap resamples; 0: no interval (``r_<q>_lo`` and ``_hi`` None).
    :returns: for each quantity q of the experiment: ``r_<q>`` Pearson r with people's judgments
        over the analysed scenarios, ``r_<q>_lo`` and ``r_<q>_hi`` its 95% bootstrap interval
        (:func:`~ppl_ige.models.btom.people.against.correlation_with_people`: subjects and
        scenarios resampled, basic interval),
        ``reference_r_<q>`` r with the authors' predictions at this beta (None where their file
        has none).
    """
    from ppl_ige.models.btom.people.against import correlation_with_people
    from ppl_ige.models.btom.people.comparison import QUANTITIES

    data, people, scenarios = experiment_inputs(experiment, data_dir)
    predictions, reference = _run_at_beta(experiment, model, beta, data, plans)
    out = {}
    for q in QUANTITIES[experiment]:
        fit = correlation_with_people(predictions[q], people, q, scenarios, n_boot=n_boot, seed=seed)
        out[f"r_{q}"] = fit["r"]
        out[f"r_{q}_lo"], out[f"r_{q}_hi"] = fit["ci"] or (None, None)
        out[f"reference_r_{q}"] = None if reference is None else reference[REFERENCE_KEY[q]]
    return out


def food_truck_columns(experiment: int) -> list[str]:
    """The header of a food-trucks sweep of ``experiment``: one row per (model, beta)."""
    from ppl_ige.models.btom.people.comparison import QUANTITIES

    per_quantity = [c for q in QUANTITIES[experiment]
                    for c in (f"r_{q}", f"r_{q}_lo", f"r_{q}_hi", f"reference_r_{q}")]
    return ["key", "experiment", "model", "beta", *per_quantity, "error"]


def policy_tables(game: str, beta: float):
    """The policy tables of grid game ``game`` at ``beta`` (Kleiman-Weiner et al. 2016), shared
    by every match of that game.

    :returns: :class:`~ppl_ige.models.grid_games.PolicyTables` (plain numpy arrays; it pickles).
    """
    from ppl_ige.models.grid_games import PolicyTables, make_game

    return PolicyTables(make_game(game), beta=beta)


GRID_GAME_COLUMNS = ["key", "game", "seed", "match_seed", "lesion", "rounds", "beta", "norm_bonus",
                     "joint_success_rate", "blue_mean_score", "yellow_mean_score", "blue_p_yellow_cooperates",
                     "yellow_p_blue_cooperates", "error"]
"""The header of a grid-game sweep: one row per (game, seed)."""


def grid_game_item(game: str, tables, *, seed: int, rounds: int, lesion: str | None,
                   norm_bonus: float) -> dict:
    """One match of a grid game, as ``ppl-ige grid-game GAME --seed SEED`` plays it.

    :param game: "A" to "D".
    :param tables: :func:`policy_tables` of the game (their beta is the match's).
    :param seed: the match's seed (the item's seed).
    :param rounds: rounds to play.
    :param lesion: None, "only-cooperate" or "only-compete".
    :param norm_bonus: the weight of the norm bonus.
    :returns: ``joint_success_rate`` (the fraction of rounds both players entered their goals),
        ``blue_mean_score`` and ``yellow_mean_score`` (points per round), and the posteriors at
        the end of the last round: ``blue_p_yellow_cooperates`` (blue's posterior that yellow
        cooperates) and ``yellow_p_blue_cooperates``.
    """
    import numpy as np

    from ppl_ige.models.grid_games import play_match

    match = play_match(game, rounds=rounds, seed=seed, lesion=lesion, beta=tables.beta,
                       norm_weight=norm_bonus, tables=tables)
    scores = np.mean([r.scores for r in match.rounds], axis=0)
    last = match.rounds[-1].p_cooperative
    return {"joint_success_rate": float(match.joint_success.mean()), "blue_mean_score": float(scores[0]),
            "yellow_mean_score": float(scores[1]), "blue_p_yellow_cooperates": float(last[0]),
            "yellow_p_blue_cooperates": float(last[1])}
