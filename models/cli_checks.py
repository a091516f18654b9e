"""The checks of a parsed ``ppl-ige`` command line that need the whole of it, run by
:func:`ppl_ige.models.cli.main` before the command: existing output files without
``--overwrite``, and options the chosen settings do not use (a ``warning:`` line each)."""

from __future__ import annotations

import argparse
import warnings

from .common.cli_support import _WRITING, CliError

__all__ = ["check_existing_outputs", "chosen_parser", "warn_unused_options", "UNUSED_OPTIONS"]


def check_existing_outputs(parser, args) -> None:
    """Refuse an existing output file (an :func:`~ppl_ige.models.common.cli_support.output_file`
    option) unless ``--overwrite`` (or ``--resume``, which continues the files a run wrote: its
    tables judge them)."""
    from pathlib import Path

    command = chosen_parser(parser, args)
    overwrite = bool(getattr(args, "overwrite", False))
    _WRITING["overwrite"] = overwrite
    if getattr(args, "resume", False):
        return
    for action in getattr(command, "_actions", ()):
        kind = getattr(action, "type", None)
        value = getattr(args, action.dest, None) if getattr(kind, "writes_file", False) else None
        if value is None or getattr(kind, "resumable", False) or overwrite:
            continue
        if Path(value).exists():
            option = action.option_strings[-1] if action.option_strings else action.dest
            also = ", --resume to continue it" if "--resume" in command._option_string_actions else ""
            raise CliError(f"{option} {value} exists: pass --overwrite to replace it{also}, or name another "
                           "file")


def chosen_parser(parser, args):
    """The subparser (or sub-subparser) that parsed ``args``: the deepest one named in them."""
    current = parser
    while True:
        action = next((a for a in current._actions if isinstance(a, argparse._SubParsersAction)), None)
        name = None if action is None else getattr(args, action.dest, None)
        if name is None or name not in action.choices:
            return current
        current = action.choices[name]


def _exact(a) -> bool:
    """Whether the run draws no random number: exact enumeration of observed frames (a file or
    a grid ``--stream``), nothing simulated."""
    observed = getattr(a, "observations", None) is not None or getattr(a, "stream", None) is not None
    return getattr(a, "method", None) == "enumerate" and observed


BATCHES = ("batch reach", "batch park", "sweep food-trucks", "sweep grid-game")
"""The commands that run their items through ``ppl_ige.parallel``."""

UNUSED_OPTIONS = (
    (None, "--particles", "particles",
     lambda a: getattr(a, "method", None) == "enumerate" and getattr(a, "goals", None) != "continuous",
     "--particles is not used by --method enumerate (exact enumeration draws no particles); it applies "
     "to --method importance and smc"),
    (("reach", "park"), "--seed", "seed", _exact,
     "--seed is not used here: exact enumeration of observed frames draws no random numbers (it seeds a "
     "simulated reach or drive, and --method importance and smc)"),
    (("grid-game",), "--seed", "seed", lambda a: getattr(a, "observe", None) is not None,
     "--seed is not used with --observe (the recorded match is judged exactly; the seed draws the moves "
     "of a match played here)"),
    (("food-trucks",), "--seed", "seed", lambda a: not getattr(a, "compare_people", False),
     "--seed is the bootstrap's seed: it is used with --compare-people only (the model's predictions "
     "are exact)"),
    (("food-trucks",), "--boot", "boot", lambda a: not getattr(a, "compare_people", False),
     "--boot is used with --compare-people only (the bootstrap of the comparison with people)"),
    (("batch reach", "batch park"), "--seed", "seed", lambda a: getattr(a, "method", None) == "enumerate",
     "--seed is not used by --method enumerate (exact enumeration of every recording draws no random "
     "numbers); it applies to --method importance and smc"),
    (BATCHES, "--chunk", "chunk", lambda a: getattr(a, "workers", None) == 0,
     "--chunk is not used with --workers 0 (the items run one by one in this process, without Dask "
     "tasks to group them into)"),
    *((("fit food-trucks",), option, dest, lambda a: getattr(a, "method", None) == "svi",
       f"{option} is not used by --method svi (it sets NUTS's chains); it applies to --method nuts")
      for option, dest in (("--warmup", "warmup"), ("--samples", "samples"), ("--chains", "chains"),
                           ("--processes", "processes"))),
    (("fit reach",), "--samples", "samples", lambda a: getattr(a, "method", None) == "map",
     "--samples is not used by --method map (one maximum a posteriori point, no draws); it applies to "
     "--method nuts"),
)
"""Options a setting of a command does not use: ``(commands, option, dest, unused(args), warning)``
(``commands`` the subcommands it applies to, None: every command with the option); a given
option that is unused is one ``warning:`` line (never silently ignored). An option that cannot go
with a setting at all (``reach --site`` without ``--mjcf``, ``grid-game --rounds`` with
``--observe``) is refused by its command instead."""


def warn_unused_options(parser, argv, args) -> None:
    """One warning per :data:`UNUSED_OPTIONS` entry given on the command line but unused."""
    command = chosen_parser(parser, args)
    known = getattr(command, "_option_string_actions", {})
    given = set()
    for token in argv:
        if token == "--":
            break
        name = token.split("=", 1)[0]
        if name.startswith("--"):
            hits = [o for o in known if o == name] or [o for o in known if o.startswith(name)]
            if len(hits) == 1:
                given.add(hits[0])
    name = getattr(command, "prog", "").partition(" ")[2]        # "reach", "batch reach"
    for commands, option, dest, unused, text in UNUSED_OPTIONS:
        mine = commands is None or name in commands
        if mine and option in given and option in known and hasattr(args, dest) and unused(args):
            warnings.warn(text, UserWarning, stacklevel=2)
