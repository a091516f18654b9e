"""``ppl-ige sweep food-trucks`` and ``ppl-ige sweep grid-game``: a model over a grid of betas or
seeds, one CSV row per item, on an embedded Dask cluster or an existing one.

* ``food-trucks`` (Baker et al. 2017): every chosen model at every beta of one experiment,
  against people's judgments: per quantity, Pearson r with people over the analysed scenarios,
  its bootstrap interval (``--boot``), and r with the authors' reference predictions. Each
  model plans once per run; the betas reuse that plan.
* ``grid-game`` (Kleiman-Weiner et al. 2016): one match per game and seed; a row's
  ``match_seed`` replays it with ``ppl-ige grid-game GAME --seed MATCH_SEED``.

Examples::

    ppl-ige sweep food-trucks --experiment 2 --beta 0.25:5:0.25 --out exp2.csv
    ppl-ige sweep food-trucks --experiment 1 --beta 1,2.5,4 --model btom,no-cost --boot 1000 --out exp1.csv
    ppl-ige sweep grid-game --games A,B,C,D --seeds 0:100 --rounds 30 --out games.csv --workers 8
    ppl-ige sweep grid-game --games C --seeds 0:50 --lesion only-compete --out c.csv --resume
"""

from __future__ import annotations

from ..btom.command import BOOT_REASON, MAX_BOOT
from ..common.cli_support import CliError, integer_between
from ..grid_games.command import beta_type, norm_bonus_type, rounds_type
from ..grid_games.constants import BETA, NORM_WEIGHT
from .runner import Table, add_run_options, print_summary, run_items

__all__ = ["register_sweeps"]


def register_sweeps(subparsers, add_command) -> None:
    """Add ``food-trucks`` and ``grid-game`` to ``ppl-ige sweep``.

    :param subparsers: the ``sweep`` command's subparsers.
    :param add_command: :func:`ppl_ige.models.common.cli_support.add_command`.
    """
    epilog = __doc__.split("Examples::")[1]
    p = add_command(subparsers, "food-trucks", help="BToM models over a grid of betas, against people",
                    description="Every chosen BToM model at every beta, against people's judgments "
                                "(Baker et al. 2017): one row per (model, beta).",
                    epilog=epilog,
                    seed_help="seed of the bootstrap (each item's derives from it and its key)",
                    json_help="print the run's summary as one JSON object")
    p.add_argument("--experiment", type=int, choices=(1, 2), required=True,
                   help="1: food trucks (78 scenarios); 2: food carts (19 scenarios)")
    p.add_argument("--beta", required=True, metavar="LIST|START:STOP:STEP",
                   help="the betas: a list 1,2.5,4 or a range 0.5:10:0.5 (STOP included when on the grid)")
    p.add_argument("--model", default="all", metavar="all|NAMES",
                   help="all, or a comma list of btom, true-belief, no-cost (default all)")
    p.add_argument("--data", metavar="DIR",
                   help="BToM data directory (default: $PPL_IGE_DATA, else where `ppl-ige data fetch` "
                        "puts them)")
    p.add_argument("--boot", type=integer_between(0, MAX_BOOT, BOOT_REASON), default=0,
                   help="bootstrap resamples of the subjects for r's 95%% interval (default 0: none)")
    add_run_options(p, "the results: one row per (model, beta)")
    p.set_defaults(func=run_food_trucks)

    p = add_command(subparsers, "grid-game", help="grid-game matches over games and seeds",
                    description="One match of two model players per game and seed (Kleiman-Weiner et al. "
                                "2016): one row per (game, seed).",
                    epilog=epilog, seed_help="the run's seed (each match's seed derives from it and its key)",
                    json_help="print the run's summary as one JSON object")
    p.add_argument("--games", default="A,B,C,D", metavar="A,B,C,D", help="the games (default all four)")
    p.add_argument("--seeds", required=True, metavar="0:N|LIST",
                   help="the seeds: 0:N (0..N-1) or a list 0,3,7")
    p.add_argument("--rounds", type=rounds_type, default=30, help="rounds per match (default 30)")
    p.add_argument("--lesion", choices=["only-cooperate", "only-compete"], default=None,
                   help="fix both players' intention (the paper's lesioned models)")
    p.add_argument("--beta", type=beta_type, default=BETA,
                   help=f"inverse temperature of the Boltzmann policies (default {BETA:g})")
    p.add_argument("--norm-bonus", type=norm_bonus_type, default=NORM_WEIGHT,
                   help=f"weight of the norm bonus (default {NORM_WEIGHT:g}; 0: no norms)")
    add_run_options(p, "the results: one row per (game, seed)")
    p.set_defaults(func=run_grid_games)


def _parsed(parse, text: str, option: str, *extra):
    """``parse(text, *extra)``, a ``ValueError`` reported as a :class:`CliError` naming ``option``."""
    try:
        return parse(text, *extra)
    except ValueError as e:
        raise CliError(f"{option}: {e}") from None


def _data_dir(args) -> str:
    """The BToM data directory, its experiment's files and people's judgments checked readable."""
    from ppl_ige.models.btom.data import DataNotFound, find_data_dir

    from .sweeps import experiment_inputs

    try:
        directory = str(find_data_dir(args.data))
        experiment_inputs(args.experiment, directory)
    except (DataNotFound, ValueError) as e:
        raise CliError(str(e)) from None
    return directory


def run_food_trucks(args) -> int:
    """``ppl-ige sweep food-trucks``: one item per (model, beta).

    :returns: the exit status (0; every item failing is a CliError, :func:`~.runner.print_summary`).
    """
    from ppl_ige.models.btom.people.comparison import MODELS
    from ppl_ige.parallel import Shared

    from .sweeps import (
        beta_key,
        food_truck_columns,
        food_truck_item,
        parse_betas,
        parse_names,
        plan_food_trucks_store,
    )

    betas = _parsed(parse_betas, args.beta, "--beta")
    models = _parsed(parse_names, args.model, "--model", MODELS, "model", "all")
    directory = _data_dir(args)
    items, keys, ident = [], [], {}
    for model in models:
        plans = Shared(plan_food_trucks_store, args.experiment, model, directory)
        for beta in betas:
            key = f"{model}@{beta_key(beta)}"
            items.append((args.experiment, model, beta, directory, plans))
            keys.append(key)
            ident[key] = {"key": key, "experiment": args.experiment, "model": model, "beta": beta}
    table = Table(args.out, food_truck_columns(args.experiment), "key", _rows(ident))
    run = {"experiment": args.experiment, "boot": args.boot, "seed": args.seed}
    summary = run_items(args, "sweep food-trucks", food_truck_item, items, keys, table, run=run,
                        kwargs={"n_boot": args.boot}, desc="model@beta")
    return print_summary(summary, args.json)


MAX_SWEEP_ROUNDS = 12_000_000
"""The most rounds of play one grid-game sweep may ask for (games x seeds x rounds): about 0.3 ms
a round, an hour on one core."""


def run_grid_games(args) -> int:
    """``ppl-ige sweep grid-game``: one match per (game, seed).

    :returns: the exit status (0; every item failing is a CliError, :func:`~.runner.print_summary`).
    """
    from ppl_ige.models.grid_games import MAPS
    from ppl_ige.parallel import Shared

    from .sweeps import GRID_GAME_COLUMNS, MAX_ITEMS, grid_game_item, parse_names, parse_seeds, policy_tables

    games = _parsed(parse_names, args.games, "--games", sorted(MAPS), "game")
    seeds = _parsed(parse_seeds, args.seeds, "--seeds")
    matches = len(games) * len(seeds)
    if matches > MAX_ITEMS:
        raise CliError(f"--games x --seeds make {matches:,} matches; at most {MAX_ITEMS:,}")
    if matches * args.rounds > MAX_SWEEP_ROUNDS:
        raise CliError(f"--games x --seeds x --rounds make {matches * args.rounds:,} rounds, more than "
                       f"{MAX_SWEEP_ROUNDS:,} (a round is about 0.3 ms of play: that is an hour on one core)")
    items, keys, ident = [], [], {}
    for game in games:
        tables = Shared(policy_tables, game, float(args.beta))
        for s in seeds:
            key = f"{game}:{s}"
            items.append((game, tables))
            keys.append(key)
            ident[key] = {"key": key, "game": game, "seed": s, "lesion": args.lesion, "rounds": args.rounds,
                          "beta": args.beta, "norm_bonus": args.norm_bonus}
    table = Table(args.out, GRID_GAME_COLUMNS, "key", _rows(ident, seed_column="match_seed"))
    run = {"rounds": args.rounds, "lesion": args.lesion, "beta": args.beta, "norm_bonus": args.norm_bonus,
           "seed": args.seed}
    summary = run_items(args, "sweep grid-game", grid_game_item, items, keys, table, run=run,
                        kwargs={"rounds": args.rounds, "lesion": args.lesion, "norm_bonus": args.norm_bonus},
                        desc="matches")
    return print_summary(summary, args.json)


def _rows(ident: dict, seed_column: str | None = None):
    """``rows(result) -> [row]``: the item's identifying cells (``ident[key]``), its values and
    its error (empty when it succeeded); ``seed_column`` also records the item's seed."""

    def rows(result) -> list[dict]:
        row = {**ident[result.key], **(result.value or {}), "error": result.error or ""}
        if seed_column is not None:
            row[seed_column] = result.seed
        return [row]

    return rows
