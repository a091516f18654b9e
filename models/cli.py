"""The ``ppl-ige`` command: a registry to which each model family adds its command.

Each family's package has a module ``command`` exposing ``register(subparsers)``, which
makes its parser with :func:`add_command` (so ``--seed``, ``--json`` and ``--plot`` read
and behave the same in every command) and sets ``func`` (a callable taking the parsed
``args`` and returning an exit status). A command module imports its heavy dependencies
inside ``func``, so ``ppl-ige --help`` stays fast.

Contract: bad input raises :class:`CliError` (or ``argparse`` rejects it); the command then
exits with status 2 and a one-line message on stderr, never a traceback. ``--json`` prints
one JSON object on stdout (:func:`print_json`), all or nothing.

Every command runs with one torch intra-op thread (``ppl_ige.threads.torch_threads(1)``):
the models' tensors are small, and there threads cost more than they give.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
import warnings

from ppl_ige.validation.errors import InputFileError, LimitError

FAMILIES = ("reaching", "parking", "btom", "grid_games", "coordination", "manipulation", "batch")
"""The model families whose ``ppl_ige.models.<family>.command`` modules register a command."""


class CliError(Exception):
    """Bad input from the user: reported as one line on stderr, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise CliError(f"{self.prog}: {_shortened_quotes(message)}")


def _shortened_quotes(message: str, limit: int = 80) -> str:
    """``message`` with every quoted value longer than ``limit`` characters cut (argparse echoes
    a rejected value whole: a 5,000-character argument made a 5,000-character line)."""
    import re

    return re.sub(r"'([^']{%d,})'" % (limit + 1), lambda m: f"'{m.group(1)[:limit]}...'", message)


def _number_at_least(convert, minimum, what: str):
    """An argparse type: ``convert(text)``, finite and >= ``minimum``."""

    def parse(text: str):
        message = f"must be {what} >= {minimum:g}, got {text!r}"
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(message) from None
        if not math.isfinite(value) or value < minimum:
            raise argparse.ArgumentTypeError(message)
        return value

    return parse


def _number_between(convert, minimum, maximum, what: str, why: str):
    """An argparse type: ``convert(text)``, finite and in [``minimum``, ``maximum``]; above the
    maximum the message says ``why``."""
    at_least = _number_at_least(convert, minimum, what)

    def parse(text: str):
        value = at_least(text)
        if value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum:g} ({why}), got {text!r}")
        return value

    return parse


def integer_between(minimum: int, maximum: int, why: str):
    """An argparse type: an integer in [``minimum``, ``maximum``] (``why`` the maximum's reason)."""
    return _number_between(int, minimum, maximum, "an integer", why)


def finite_between(minimum: float, maximum: float, why: str):
    """An argparse type: a number in [``minimum``, ``maximum``] (``why`` the maximum's reason)."""
    return _number_between(float, minimum, maximum, "a finite number", why)


def integer_at_least(minimum: int):
    """An argparse type: an integer >= ``minimum``."""
    return _number_at_least(int, minimum, "an integer")


def finite_at_least(minimum: float):
    """An argparse type: a finite number >= ``minimum``."""
    return _number_at_least(float, minimum, "a finite number")


seed = integer_at_least(0)
"""An argparse type: a random seed, an integer >= 0."""

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
"""The file types ``--plot`` writes (matplotlib picks the format from the suffix)."""


def output_file(default_suffix: str, suffixes: tuple):
    """An argparse type: a file the command will write, checked before any work.

    The path gets ``default_suffix`` when it has none (``fig`` -> ``fig.png``), and the command
    writes and prints that path. Refused, with the reason: an existing directory, a suffix not
    in ``suffixes``, a folder that does not exist or cannot be written.
    """

    def parse(text: str) -> str:
        import os
        from pathlib import Path

        if not text.strip():
            raise argparse.ArgumentTypeError("needs a file name")
        path = Path(text).expanduser()
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a directory, not a file to write")
        if path.suffix == "":
            path = path.with_name(path.name + default_suffix)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: writes {', '.join(suffixes)} files, not {path.suffix}")
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: the folder {folder} does not exist")
        if not os.access(folder, os.W_OK):
            raise argparse.ArgumentTypeError(f"{text}: the folder {folder} is not writable")
        if path.exists() and not os.access(path, os.W_OK):
            raise argparse.ArgumentTypeError(f"{text}: the file exists and is not writable")
        return str(path)

    return parse


def add_command(subparsers, name: str, *, help: str, doc: str | None = None, description: str | None = None,
                epilog: str | None = None, seed_help: str | None = None, plot_help: str | None = None,
                json_help: str = "print one JSON object instead of a summary") -> argparse.ArgumentParser:
    """A family's subcommand with the options every command shares.

    :param doc: a module docstring: its first line and everything after the blank line
        become the description (``description`` overrides it).
    :param seed_help: add ``--seed`` (an integer >= 0, default 0) with this help.
    :param plot_help: add ``--plot FILE`` with this help.
    :returns: the parser, for the family's own options.
    """
    if description is None and doc is not None:
        lines = doc.splitlines()
        description = lines[0] + ("\n\n" + "\n".join(lines[2:]) if len(lines) > 2 else "")
    p = subparsers.add_parser(name, help=help, description=description, epilog=epilog,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    if seed_help is not None:
        p.add_argument("--seed", type=seed, default=0, help=f"{seed_help} (default 0)")
    if plot_help is not None:
        p.add_argument("--plot", metavar="FILE", type=output_file(".png", FIGURE_SUFFIXES),
                       help=f"{plot_help}; .png, .pdf or .svg (.png added when the name has none)")
    p.add_argument("--json", action="store_true", help=json_help)
    return p


def save_figure(draw, path: str, *args, **kwargs) -> None:
    """Draw a figure into ``path`` with ``draw(*args, path=path, **kwargs)`` on matplotlib's
    file backend; a path that cannot be written is a :class:`CliError`."""
    import matplotlib

    matplotlib.use("Agg")
    try:
        draw(*args, path=path, **kwargs)
    except OSError as e:
        raise CliError(f"--plot: cannot write {path}: {e}") from None


def print_json(obj) -> None:
    """Print ``obj`` as one JSON object on stdout (all or nothing: a result that is not finite
    is bad input, reported as :class:`CliError`)."""
    try:
        text = json.dumps(obj, allow_nan=False)
    except ValueError:
        message = "the result is not finite (NaN or infinity): check the input's values and units"
        raise CliError(message) from None
    sys.stdout.write(text + "\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``ppl-ige`` parser, with every family's command registered."""
    parser = _Parser(prog="ppl-ige", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    for family in FAMILIES:
        importlib.import_module(f"ppl_ige.models.{family}.command").register(sub)
    return parser


def main(argv=None) -> int:
    """Run the command of ``argv`` (default ``sys.argv[1:]``) and return its exit status: 0, or
    2 with one ``error:`` line on stderr. Warnings raised while the command runs (an iLQG plan
    that stopped short, say) are held and printed after it succeeds, one ``warning:`` line each,
    so a refused input still answers with exactly one line."""
    parser = build_parser()
    held: list = []
    try:
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            raise CliError(f"{parser.prog}: a command is required: one of {', '.join(_commands(parser))} "
                           "(ppl-ige --help lists them)")
        from ppl_ige.threads import torch_threads

        with torch_threads(1), warnings.catch_warnings(record=True) as held:
            warnings.simplefilter("always")
            status = args.func(args)
        _print_warnings(held)
    except CliError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except INPUT_ERRORS as e:
        print(f"error: {input_error_message(e)}", file=sys.stderr)
        return 2
    except (InputFileError, LimitError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0 if status is None else int(status)


def _commands(parser) -> list[str]:
    """The names of the registered commands."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return list(action.choices)


def _print_warnings(held) -> None:
    """One ``warning:`` line on stderr per distinct warning message, in order."""
    seen = set()
    for w in held:
        text = " ".join(str(w.message).split())
        if text not in seen:
            seen.add(text)
            print(f"warning: {text}", file=sys.stderr)


INPUT_ERRORS = (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError, MemoryError)
"""What reading or sizing the user's input can raise anywhere below a command: reported as one
line and exit 2, never a traceback (a command names the file and field itself where it can)."""


def input_error_message(e: BaseException) -> str:
    """One line for an :data:`INPUT_ERRORS` exception."""
    if isinstance(e, RecursionError):
        return "the input is nested too deeply to read (a JSON file of nested lists or objects?)"
    if isinstance(e, MemoryError):
        return "not enough memory for this input: ask for fewer frames, particles or items"
    if isinstance(e, json.JSONDecodeError):
        return f"not valid JSON: {e}"
    if isinstance(e, UnicodeDecodeError):
        return f"not UTF-8 text: {e}"
    where = f" {e.filename}" if getattr(e, "filename", None) else ""
    return f"cannot use{where}: {e.strerror or e}"


if __name__ == "__main__":
    from ppl_ige.models.cli import main as installed_main  # one CliError class, not two

    sys.exit(installed_main())
