"""``ppl-ige food-trucks``: beliefs and desires from a path (Baker et al. 2017, Experiments 1 and 2).

Examples::

    ppl-ige food-trucks --scenario 1                        # Experiment 1, scenario 1, beta 2.5
    ppl-ige food-trucks --model true-belief --json          # all 78 scenarios, TrueBelief lesion
    ppl-ige food-trucks --layout 1 --world M --path "2,2 1,2 1,3 1,4 2,4 3,4"   # a path of your own
    ppl-ige food-trucks --experiment 2 --scenario 4 --json  # food carts
    ppl-ige food-trucks --compare-people --plot people.png  # the models against people's judgments
    ppl-ige food-trucks --experiment 2 --compare-people --people my_lab.csv --json
"""

from __future__ import annotations

import math
import sys

from ..common.cli_support import CliError, add_command, integer_between, print_json, save_figure, seed

WORLD_NAMES = {"L": 0, "M": 1, "none": 2}
DEFAULT_BETA = {1: 2.5, 2: 1.5}


MAX_BETA = 1e4
"""The largest action-noise beta: at 1e4 the agent's softmax over action values is already a hard
max in double precision (Experiment 1 scenario 1's posteriors at 1e3 and 1e4 agree to 1e-5);
at 1e308 the values overflow and every move has probability 0."""
MAX_BOOT = 100_000
"""The most bootstrap resamples of ``--compare-people``: the bootstrap draws a (resamples x
subjects) matrix of indices and one of counts (``against_people._bootstrap_weights``), 8 bytes
each, so 100,000 resamples of Experiment 2's 176 subjects hold 0.28 GB."""
BOOT_REASON = ("the bootstrap holds two resamples x subjects matrices: 100,000 of Experiment 2's "
               "176 subjects are 0.28 GB")


def register(subparsers) -> None:
    from .data_command import register as register_data

    register_data(subparsers)
    p = add_command(subparsers, "food-trucks",
                    help="infer an agent's desires and beliefs from its path (BToM food trucks)",
                    description="Beliefs and desires from a path (Baker et al. 2017, Experiments 1 and 2).",
                    epilog=__doc__.split("Examples::")[1],
                    plot_help="save the grid, path and inferred desire/belief (one scenario)",
                    json_help="print one JSON object")
    p.add_argument("--experiment", type=int, choices=(1, 2), default=1,
                   help="1: food trucks (78 scenarios); 2: food carts (19 scenarios)")
    p.add_argument("--scenario", type=int, help="scenario id (default: all)")
    p.add_argument("--beta", type=float, help="action noise (softmax) beta > 0 (default 2.5; 1.5 for exp 2)")
    p.add_argument("--model", choices=("btom", "true-belief", "no-cost"), default="btom",
                   help="the full model or a lesion")
    p.add_argument("--world", choices=tuple(WORLD_NAMES),
                   help="what the hidden spot holds (overrides the scenario's)")
    p.add_argument("--layout", type=int, choices=(1, 2, 3),
                   help="wall layout of a path of your own (with --path)")
    p.add_argument("--path", help='cells "x,y x,y ... [eat]" (1-based, Experiment 1 coordinates)')
    p.add_argument("--data", metavar="DIR",
                   help="BToM data directory (default: $PPL_IGE_DATA, else where `ppl-ige data fetch` "
                        "puts them)")
    p.add_argument("--compare-people", action="store_true",
                   help="hold BToM, TrueBelief, NoCost and the authors' motion heuristic against people's "
                        "judgments: r with a bootstrap interval, the best beta (--plot: scatter and bars)")
    p.add_argument("--people", metavar="FILE.csv",
                   help="people's judgments in the long CSV format (default: the release's, from the data "
                        "directory)")
    p.add_argument("--people-scale", metavar="LOW:HIGH",
                   help="the rating scale of --people (default the experiment's: 1:7, or 0:10 for "
                        "Experiment 2); ratings outside it are refused, another scale is mapped onto the "
                        "experiment's")
    p.add_argument("--boot", type=integer_between(0, MAX_BOOT, BOOT_REASON), default=1000,
                   help="bootstrap resamples of subjects and scenarios (with --compare-people; 0: no "
                        "intervals; default 1000)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the bootstrap (default 0)")
    p.set_defaults(func=run)


def _check(args) -> float:
    beta = DEFAULT_BETA[args.experiment] if args.beta is None else args.beta
    if not (math.isfinite(beta) and 0 < beta <= MAX_BETA):
        raise CliError(f"--beta must be a number in (0, {MAX_BETA:g}], got {beta} (beyond it the agent's "
                       "softmax is already a hard max in double precision, and larger values overflow)")
    if args.compare_people:
        options = (("--scenario", args.scenario), ("--path", args.path), ("--world", args.world),
                   ("--layout", args.layout))
        given = [name for name, value in options if value is not None]
        if args.model != "btom":
            given.append("--model")
        if given:
            raise CliError(f"--compare-people runs every model on every scenario; drop {', '.join(given)}")
        if args.people_scale is not None:
            from ppl_ige.models.btom.data import parse_scale

            if args.people is None:
                raise CliError("--people-scale is the scale of your own --people FILE.csv (the release's is "
                               "known)")
            try:
                parse_scale(args.people_scale)
            except ValueError as e:
                raise CliError(f"--people-scale: {e}") from None
        return beta
    if args.people is not None:
        raise CliError("--people goes with --compare-people")
    if args.people_scale is not None:
        raise CliError("--people-scale goes with --compare-people --people FILE.csv")
    if args.path is not None:
        if args.experiment != 1:
            raise CliError("--path scores Experiment 1 paths only")
        if args.scenario is not None:
            raise CliError("give either --scenario or --path, not both")
        if args.layout is None or args.world is None:
            raise CliError("--path needs --layout 1|2|3 and --world L|M|none")
    elif args.layout is not None:
        raise CliError("--layout goes with --path")
    if args.experiment == 2 and args.world is not None:
        raise CliError("--world applies to Experiment 1 (Experiment 2 infers the world)")
    if args.plot is not None and args.scenario is None and args.path is None:
        raise CliError("--plot needs one scenario (--scenario ID or --path)")
    return beta


def run(args) -> int:
    beta = _check(args)
    from ppl_ige.threads import torch_threads

    with torch_threads(1):          # many small tensor ops: threads cost more than they give
        if args.compare_people:
            return _run_compare(args, beta)
        if args.experiment == 2:
            return _run_exp2(args, beta)
        return _run_exp1(args, beta)


def _run_exp2(args, beta: float) -> int:
    from ppl_ige.models.btom.carts.experiment import run_experiment2
    from ppl_ige.models.btom.data import DataNotFound

    ids = None if args.scenario is None else [args.scenario]
    try:
        result = run_experiment2(beta, model=args.model, scenario_ids=ids, data_dir=args.data)
    except DataNotFound as e:
        raise CliError(str(e)) from None
    except (KeyError, ValueError) as e:
        raise CliError(str(e).strip("'\"")) from None
    if args.plot is not None:
        raise CliError("--plot draws Experiment 1 only")
    if args.json:
        print_json(result.to_json())
    else:
        print(f"Experiment 2 (food carts), model {args.model}, beta {beta}: P(arrangement w1..w6)")
        for s in result.scenarios:
            print(f"  scenario {s['id']:2d}: " + " ".join(f"{v:.3f}" for v in s["arrangements"]))
        _print_timing(result)
    return 0


def _run_exp1(args, beta: float) -> int:
    from ppl_ige.models.btom.data import DataNotFound, load_exp1
    from ppl_ige.models.btom.trucks import world as tw
    from ppl_ige.models.btom.trucks.experiment import run_experiment1
    from ppl_ige.models.btom.trucks.world import TruckWorlds

    try:
        data = load_exp1(args.data)
    except (DataNotFound, ValueError) as e:
        raise CliError(str(e)) from None
    body = TruckWorlds.from_stimuli(data.stimuli)
    world = None if args.world is None else WORLD_NAMES[args.world]
    try:
        if args.path is not None:
            scenarios = [tw.scenario_from_path(body, args.layout - 1, world, tw.parse_path(args.path))]
        elif args.scenario is not None:
            scenarios = [tw.stimulus_scenario(body, data.scenario(args.scenario), world)]
        else:
            scenarios = [tw.stimulus_scenario(body, s, world) for s in data.scenarios]
    except KeyError as e:
        raise CliError(str(e).strip("'\"")) from None
    except ValueError as e:
        raise CliError(str(e)) from None
    if any(len(s.actions) == 0 for s in scenarios):
        raise CliError("a path needs at least one move")
    show_progress = not args.json and sys.stderr.isatty() and len(scenarios) > 1
    result = run_experiment1(beta, model=args.model, scenarios=scenarios, data=data, progress=show_progress)
    if args.plot is not None:
        from ppl_ige.models.btom.trucks.model import FoodTruckScene
        from ppl_ige.models.btom.trucks.plots import plot_scenario

        save_figure(plot_scenario, args.plot, FoodTruckScene(body), scenarios[0], result.posteriors[0],
                    title=_title(scenarios[0], args))
    if args.json:
        print_json(result.to_json())
        return 0
    print(f"Experiment 1 (food trucks), model {args.model}, beta {beta}")
    print("  id   desire K     L     M    belief L     M  none")
    for row in result.scenarios:
        d, b = row["desire"], row["belief"]
        print(f"  {row['id']:2d}        {d[0]:.2f}  {d[1]:.2f}  {d[2]:.2f}"
              f"         {b[0]:.2f}  {b[1]:.2f}  {b[2]:.2f}")
    _print_timing(result)
    if args.plot is not None:
        print(f"plot saved to {args.plot}")
    return 0


def _with_corrected(out: dict, comparison, n_boot: int, seed: int) -> dict:
    """``out`` with, per model and quantity, keys added beside ``r`` and ``ci`` (which stay the
    paper's r with these subjects' summary): ``reliability`` of people's summary, ``r_corrected``
    (the correlation with the population's summary, corrected for the subjects' noise) and its
    ``ci_corrected`` from the same resamples (:mod:`.people.attenuation`)."""
    from ppl_ige.models.btom.people.against import correlation_with_people
    from ppl_ige.models.btom.people.attenuation import bootstrap_reliability

    people, scenarios = comparison.people, list(comparison.scenarios)
    for q in comparison.quantities:
        rel = bootstrap_reliability(people, q, scenarios, n_boot, seed)
        summaries = (comparison.people_means[q], comparison.people_boot[q])
        for model, rows in comparison.predictions.items():
            fit = correlation_with_people(dict(zip(scenarios, rows[q])), people, q, scenarios, n_boot=n_boot,
                                          seed=seed, summaries=summaries, reliability=rel)
            ci = fit["ci_corrected"]
            out["models"][model][q].update(reliability=_finite(fit["reliability"]),
                                           r_corrected=_finite(fit["r_corrected"]),
                                           ci_corrected=None if ci is None else [_finite(v) for v in ci])
    return out


def _finite(value) -> float | None:
    """A float for the JSON, None (null) where it is not finite (a reliability not positive, too
    few subjects): the corrected keys never make the command fail."""
    value = float(value)
    return value if math.isfinite(value) else None


def _run_compare(args, beta: float) -> int:
    from ppl_ige.models.btom import data as btom_data
    from ppl_ige.models.btom.people.comparison import compare_with_people

    loader = btom_data.load_exp1 if args.experiment == 1 else btom_data.load_exp2
    try:
        data = loader(args.data)
        scale = None if args.people_scale is None else btom_data.parse_scale(args.people_scale)
        people = btom_data.load_people(args.experiment, args.data if args.people is None else None,
                                       args.people, scale=scale)
        heuristic = btom_data.load_motion_heuristic(args.experiment, data.directory, data.stimuli)
    except (btom_data.DataNotFound, ValueError) as e:
        raise CliError(str(e)) from None
    show_progress = not args.json and sys.stderr.isatty()
    try:
        comparison = compare_with_people(args.experiment, people, data, beta=beta, motion_heuristic=heuristic,
                                         n_boot=args.boot, seed=args.seed, progress=show_progress)
    except (KeyError, ValueError) as e:
        raise CliError(str(e).strip("'\"")) from None
    saved = []
    if args.plot is not None:
        from pathlib import Path

        from ppl_ige.models.btom.people.plots import plot_group_bars, plot_scatter

        bars = Path(args.plot)
        bars = str(bars.with_name(f"{bars.stem}_bars{bars.suffix or '.png'}"))
        save_figure(plot_scatter, args.plot, comparison)
        save_figure(plot_group_bars, bars, comparison, models=("btom", "true-belief", "no-cost"))
        saved = [args.plot, bars]
    if args.json:
        print_json(_with_corrected(comparison.to_json(), comparison, args.boot, args.seed))
        return 0
    print(f"Experiment {args.experiment}: models against {len(people.subjects)} people's judgments, "
          f"{len(comparison.scenarios)} scenarios, {args.boot} bootstrap resamples of subjects and scenarios")
    print("  model             quantity  beta   r      95% CI (basic-t)  best beta (95% CI)   "
          "held-out r (best beta; reported beta)")
    for model, by_quantity in comparison.stats.items():
        for q, st in by_quantity.items():
            b = comparison.betas[model]
            fit = "-" if st["best_beta"] is None else f"{st['best_beta']:g}"
            if st["best_beta_ci"] is not None:
                fit += " ({:.2g}-{:.2g})".format(*st["best_beta_ci"])
            ci = "-" if st["ci"] is None else "[{:.3f}, {:.3f}]".format(*st["ci"])
            both = st["cv"]["both"]
            print(f"  {model:17s} {q:8s}  {'-' if b is None else f'{b:g}':5s}  {st['r']:.3f}  {ci:16s}  "
                  f"{fit:19s}  {both['r']:.3f}; {both['r_fixed']:.3f}")
    t = comparison.timing_s
    print(f"timing: models {t['models']:.1f} s, comparison {t['compare']:.2f} s")
    for path in saved:
        print(f"plot saved to {path}")
    return 0


def _print_timing(result) -> None:
    print(f"timing: plan {result.timing_s['plan']:.2f} s, infer {result.timing_s['infer']:.2f} s")


def _title(scenario, args) -> str:
    from ppl_ige.models.btom.trucks.world import WORLDS

    what = f"scenario {scenario.id}" if args.path is None else "your path"
    return (f"{what}: layout {scenario.layout + 1}, hidden spot holds {WORLDS[scenario.world]}, "
            f"model {args.model}")
