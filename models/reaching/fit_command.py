"""``ppl-ige fit reach``: fit a person's reaching model to labelled recordings, write a scene file.

Reads a table of demonstrations (``--demonstrations FILE.csv``: columns ``file``, a recording
relative to the table, and ``item``, its row of ``--targets``, empty for a recording that is not
a reach to an item; with ``--split NAME`` only the rows whose ``split`` is NAME), fits the
person's model (:mod:`~.person_fit`: observation and motion noise, the hand's damping, the
cost's effort-accuracy trade-off, Fitts' law and its spread by NUTS) to them, prints the
fitted values with their 90 % intervals, and writes the scene (``--out person.json``), which
``reach --scene``, ``reach --stream --scene`` and ``batch reach --scene`` read. Nothing is
written when the fit fails. ``--json`` prints the fit's record.
"""

from __future__ import annotations

from ..common.cli_support import CliError, integer_between, output_file
from .person_command import add_person_options, parse_up


def register_fit_reach(subparsers, add_command) -> None:
    """Add ``fit reach``."""
    p = add_command(
        subparsers,
        "reach",
        help="fit a person's reaching model to labelled recordings",
        doc=__doc__,
        seed_help="the seed of the search subset, the bootstrap and NUTS",
        json_help="print the fit's record as one JSON object",
    )
    p.add_argument(
        "--demonstrations",
        metavar="FILE.csv",
        required=True,
        help="the labelled recordings: columns file, item (and split)",
    )
    p.add_argument("--split", metavar="NAME", help="only the rows whose split column is NAME (e.g. train)")
    p.add_argument(
        "--targets",
        metavar="ITEMS.csv",
        required=True,
        help="the items: header x,y,z or name,x,y,z, in --units",
    )
    add_person_options(p, body=False)
    p.add_argument(
        "--method",
        choices=("nuts", "map"),
        default="nuts",
        help="the duration prior's fit: NUTS posterior draws (default) or the MAP by SVI",
    )
    p.add_argument(
        "--samples",
        type=integer_between(20, 5000, "a NUTS chain of more draws adds little here"),
        default=300,
        metavar="N",
        help="NUTS draws per chain after as many warm-up steps (default 300)",
    )
    p.add_argument(
        "--out",
        metavar="FILE.json",
        required=True,
        type=output_file(".json", (".json",)),
        help="the fitted scene file to write",
    )
    p.set_defaults(func=run)


def _print_summary(record: dict, out: str) -> None:
    print(
        f"fitted to {record['recordings']['used']} recordings "
        f"({len(record['recordings']['skipped'])} skipped) in {record['seconds']:.0f} s"
    )
    print(f"{'parameter':<20} {'value':>10}  {'90% interval':<24} unit")
    for name, p in record["parameters"].items():
        if isinstance(p["value"], list):  # a vector (the path's via-point): a row per coordinate
            axes = ("up", "side") if len(p["value"]) == 2 else ("x", "y", "z")
            for axis, v, lo, hi in zip(axes, p["value"], *p["interval"]):
                print(f"{name + '.' + axis:<20} {v:>10.4g}  {f'{lo:.4g} .. {hi:.4g}':<24} {p['unit']}")
            continue
        interval = p.get("interval")
        text = (
            f"{interval[0]:.4g} .. {interval[1]:.4g}"
            if interval
            else "grid " + "/".join(f"{v:g}" for v in p["grid"])
        )
        print(f"{name:<20} {p['value']:>10.4g}  {text:<24} {p['unit']}")
    lm = record["log_marginal_per_recording"]
    print(
        f"log marginal likelihood per recording ({lm['on']}): {lm['before']:.1f} before the fit, "
        f"{lm['after']:.1f} after"
    )
    diag = record["diagnostics"]
    if diag:
        rhat = max((v["r_hat"] for v in diag.values() if isinstance(v, dict)), default=float("nan"))
        print(f"NUTS: max R-hat {rhat:.3f}, {diag.get('divergences', 0)} divergences")
    for s in record["recordings"]["skipped"][:10]:
        print(f"skipped {s['file']} (line {s['line']}): {s['reason']}")
    print(f"scene: {out}")


def run(args) -> int:
    import math
    import sys

    from ppl_ige.validation.output_files import atomic_output

    from ..common.cli_support import print_json
    from .person_data import PersonDataError, read_demonstrations
    from .person_fit import fit_person
    from .person_scene import RATE_RANGE_HZ

    if args.rate is None:
        raise CliError("fit reach needs --rate HZ (the recordings' frames per second)")
    if not (math.isfinite(args.rate) and RATE_RANGE_HZ[0] <= args.rate <= RATE_RANGE_HZ[1]):
        raise CliError(
            f"--rate must be {RATE_RANGE_HZ[0]:g}-{RATE_RANGE_HZ[1]:g} frames a second, got {args.rate:g}"
        )
    if args.up is not None:
        parse_up(args.up)
    from .person_command import person_scene_from_options

    base = person_scene_from_options(args.targets, args.units, args.rate, args.up)
    progress = sys.stderr.isatty() and not args.json  # bars on a terminal only, never in a pipe or a log
    try:
        demos = read_demonstrations(
            args.demonstrations, len(base.targets), base.units, base.rate_hz, args.split, progress=progress
        )
    except PersonDataError as e:
        raise CliError(str(e)) from None
    result = fit_person(
        base,
        demos.usable,
        demos.skipped,
        method=args.method,
        samples=args.samples,
        warmup=args.samples,
        seed=args.seed,
        progress=progress,
    )
    with atomic_output(args.out, "--out", overwrite=getattr(args, "overwrite", False)) as tmp:
        result.scene.save(tmp)
    if args.json:
        print_json({**result.record, "scene": args.out})
    else:
        _print_summary(result.record, args.out)
    return 0
