"""``ppl-ige fit food-trucks``: fit the BToM observer to people's ratings, subject by subject.

Each subject's rationality beta (how rational they take the agent to be) and rating offset and
scale are drawn from group distributions; the observer's inference over desires, beliefs and
worlds is exact inside. SVI (fast) or NUTS fits BToM, TrueBelief, NoCost and the motion
heuristic; PSIS-LOO compares them; k-fold cross-validation over subjects and over scenarios
gives the correlation of held-out predictions with held-out people (Baker et al. 2017).

Examples::

    ppl-ige fit food-trucks --out fit.json                            # Experiment 1, SVI
    ppl-ige fit food-trucks --method nuts --out fit.json --plot fit.png
    ppl-ige fit food-trucks --experiment 2 --people my_lab.csv --out fit2.json
"""

from __future__ import annotations

import os
import sys

from .model_names import FIT_MODELS

MAX_STEPS = 100_000
MAX_SAMPLES = 20_000
MAX_FOLDS = 20


def register_fit_food_trucks(subparsers, add_command) -> None:
    """Add ``food-trucks`` to the ``fit`` command's sub-commands."""
    from ..common.cli_support import integer_between, output_file
    from .fit.nuts_defaults import NUTS_CHAINS

    p = add_command(subparsers, "food-trucks",
                    help="fit BToM to people's ratings (hierarchical, SVI or NUTS)",
                    doc=__doc__, seed_help="the seed of the fits, the folds and the posterior draws",
                    plot_help="save ArviZ's trace plot of the group parameters (and FILE_posterior: each "
                              "subject's beta)",
                    json_help="also print FIT.json's object on stdout")
    p.add_argument("--experiment", type=int, choices=(1, 2), default=1,
                   help="1: food trucks (desires and beliefs, 1..7); 2: food carts (arrangements, 0..10)")
    p.add_argument("--people", metavar="FILE.csv",
                   help="ratings in the long CSV format (default: the release's, from the data directory); "
                        "any subset of the scenarios")
    p.add_argument("--data", metavar="DIR", help="BToM data directory (default: $PPL_IGE_DATA, else where "
                                                 "`ppl-ige data fetch` puts them)")
    p.add_argument("--model", choices=FIT_MODELS, default="btom",
                   help="the model whose parameters FIT.json reports (all are fitted and compared)")
    p.add_argument("--method", choices=("svi", "nuts"), default="svi",
                   help="svi (default, fast) or nuts (preconditioned by the SVI fit)")
    p.add_argument("--out", metavar="FIT.json", required=True, type=output_file(".json", (".json",)),
                   help="where to write the fit (written only when everything succeeded)")
    p.add_argument("--folds", type=integer_between(2, MAX_FOLDS, "folds of the cross-validation"), default=4,
                   help="k of the k-fold cross-validations over subjects and over scenarios (default 4)")
    p.add_argument("--steps", type=integer_between(10, MAX_STEPS, "SVI steps"), default=1500,
                   help="SVI steps (default 1500)")
    p.add_argument("--warmup", type=integer_between(10, MAX_SAMPLES, "NUTS warm-up"), default=300,
                   help="NUTS warm-up steps per chain (default 300)")
    p.add_argument("--samples", type=integer_between(10, MAX_SAMPLES, "NUTS samples"), default=500,
                   help="NUTS samples per chain (default 500)")
    p.add_argument("--chains", type=integer_between(1, 8, "NUTS chains"), default=NUTS_CHAINS,
                   help=f"NUTS chains (default {NUTS_CHAINS}; R-hat needs at least 2)")
    p.add_argument("--processes", type=integer_between(1, 64, "NUTS worker processes"), default=None,
                   help="NUTS chains sampled at once, one worker process each (default: one per chain, at "
                        "most the CPUs this process may use; 1: one after another)")
    p.add_argument("--draws", type=integer_between(20, MAX_SAMPLES, "posterior draws from the SVI guide"),
                   default=1000, help="posterior draws taken from each SVI fit (default 1000)")
    p.set_defaults(func=run)


def _load(args):
    from ..common.cli_support import CliError
    from . import data as btom_data

    loader = btom_data.load_exp1 if args.experiment == 1 else btom_data.load_exp2
    try:
        data = loader(args.data)
        people = (btom_data.load_people(args.experiment, args.data) if args.people is None
                  else _lab_people(args.people, args.experiment))
        heuristic = btom_data.load_motion_heuristic(args.experiment, data.directory, data.stimuli)
    except (btom_data.DataNotFound, ValueError) as e:
        raise CliError(str(e)) from None
    return data, people, heuristic


def _lab_people(path: str, experiment: int):
    """A lab's ratings in the long CSV format: any subset of the experiment's scenarios (the fit
    checks them against the experiment and the scale itself, :class:`.fit.ratings.Ratings`)."""
    from pathlib import Path

    from .data.judgments import read_people_csv

    if not Path(path).is_file():
        raise ValueError(f"--people {path}: no such file (or not a regular file)")
    people = read_people_csv(path)
    if people.experiment != experiment:
        raise ValueError(f"{path} holds Experiment {people.experiment}'s judgments, not Experiment "
                         f"{experiment}'s (pass --experiment {people.experiment})")
    return people


def run(args) -> int:
    from ..common.cli_support import CliError, print_json
    from .fit.run import fit_food_trucks

    data, people, heuristic = _load(args)
    if args.model == "motion-heuristic" and heuristic is None:
        raise CliError("--model motion-heuristic: the data directory has no motion-heuristic predictions")
    progress = not args.json and sys.stderr.isatty()
    try:
        result = fit_food_trucks(args.experiment, people, data, model=args.model, method=args.method,
                                 motion_heuristic=heuristic, folds=args.folds, seed=args.seed,
                                 svi_steps=args.steps, warmup=args.warmup, samples=args.samples,
                                 chains=args.chains, processes=args.processes, draws=args.draws,
                                 progress=progress)
    except (KeyError, ValueError) as e:
        raise CliError(str(e).strip("'\"")) from None
    document = result.to_json()
    saved = _plots(result, args.plot) if args.plot else []
    _write_json(document, args.out)
    if args.json:
        print_json(document)
        return 0
    _print_summary(result, document)
    for path in [args.out] + saved:
        print(f"saved {path}")
    return 0


def _write_json(document: dict, path: str) -> None:
    """Write ``document`` whole or not at all (a temporary file renamed into place)."""
    import json

    from ..common.cli_support import CliError

    try:
        text = json.dumps(document, allow_nan=False, indent=1)
    except ValueError:
        raise CliError("the fit is not finite (NaN or infinity): check the ratings") from None
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "w") as fh:
            fh.write(text + "\n")
        os.replace(tmp, path)
    except OSError as e:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise CliError(f"--out: cannot write {path}: {e.strerror or e}") from None


def _plots(result, path: str) -> list[str]:
    from pathlib import Path

    from ..common.cli_support import save_figure
    from .fit.plots import plot_subject_betas, plot_trace

    second = Path(path)
    second = str(second.with_name(f"{second.stem}_posterior{second.suffix}"))
    save_figure(plot_trace, path, result)
    if result.fit.uses_beta:
        save_figure(plot_subject_betas, second, result)
        return [path, second]
    return [path]


def _ranges(numbers) -> str:
    """Sorted numbers as runs, ``[1, 2, 3, 5]`` -> ``"1-3, 5"``."""
    runs, numbers = [], sorted(int(n) for n in numbers)
    for n in numbers:
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)


def _print_summary(result, doc: dict) -> None:
    ratings = result.ratings
    print(f"Experiment {result.experiment}: {result.model} fitted by {result.method} to "
          f"{len(ratings.subjects)} "
          f"subjects x {len(ratings.scenarios)} scenarios ({ratings.n} ratings)")
    print(f"  scenarios used: {_ranges(ratings.scenarios)}")
    excluded = doc["excluded"]
    for what in ("subjects", "scenarios"):
        if excluded.get(what):
            print(f"  excluded {what} {', '.join(map(str, excluded[what]))}: {excluded['reasons'][what]}")
    if doc["group"]["beta"] is not None:
        g = doc["group"]["beta"]
        print(f"  group beta (population median) {g['mean']:.2f} "
              f"[{g['interval'][0]:.2f}, {g['interval'][1]:.2f}]")
        from .fit.table import reaches_ends

        bottom, top = doc["beta_range"]
        print("  subject   beta   95% interval")
        at_end = 0
        for label, s in doc["subjects"].items():
            b = s["beta"]
            (lo, hi), (low, high) = b["interval"], reaches_ends(b["interval"], doc["beta_range"])
            at_end += low or high
            print(f"  {label:8s} {b['mean']:6.2f}  [{f'<={bottom:g}' if low else f'{lo:.2f}'}, "
                  f"{f'{top:.0f}+' if high else f'{hi:.2f}'}]")
        if at_end:
            print(f"  {at_end} of {len(doc['subjects'])} intervals reach an end node of the beta table, "
                  f"which takes every beta beyond it ({top:.0f}+: above {top:g}; <={bottom:g}: below): "
                  f"there the data bound beta on one side only")
    d = doc["diagnostics"]
    if result.method == "nuts":
        print(f"  NUTS: R-hat max {d['r_hat_max']:.3f}, bulk ESS min {d['ess_bulk_min']:.0f}, "
              f"{d['divergences']} divergences")
    held = doc["held_out"]
    for q in ratings.quantities:
        print(f"  held-out r ({q}): subjects {held[q]['r']:.3f}, "
              f"scenarios {held['scenarios']['r'][q]['r']:.3f}")
    print("  model               elpd (PSIS-LOO)     se   elpd_diff    dse")
    for m, c in sorted(doc["comparison"].items(), key=lambda kv: -kv[1]["elpd"]):
        print(f"  {m:18s} {c['elpd']:12.1f} {c['se']:8.1f} {c.get('elpd_diff', 0.0):10.1f} "
              f"{c.get('dse', 0.0):7.1f}")
    print(f"timing: tables {doc['timing_s']['tables']:.1f} s, fits {doc['timing_s']['fits']:.1f} s, "
          f"cross-validation {doc['timing_s']['cross_validation']:.1f} s")
