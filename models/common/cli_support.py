"""The ``ppl-ige`` command's shared pieces: a leaf module every family's command imports.

:class:`CliError` (bad input: one ``error:`` line, exit status 2), the argparse option types
(bounded integers and numbers, :data:`seed`, :func:`output_file`), :func:`add_command` (the
options every command shares), :func:`save_figure` and :func:`print_json` (the outputs), the
Ctrl-C report (:class:`Interrupted`) and the one-line message helpers (:func:`sanitized`,
:func:`input_error_message`).

It imports nothing of the models (only the standard library and
:mod:`ppl_ige.validation`), so the arrows point one way: :mod:`ppl_ige.models.cli` (the
registry and ``main``) imports each family's ``command`` module, and each of those imports
this module, never ``cli`` back (docs/architecture.md, The command line).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from ppl_ige.validation.errors import InputFileError

__all__ = [
    "CliError", "Interrupted", "INTERRUPTED", "INPUT_ERRORS", "MAX_SEED", "FIGURE_SUFFIXES",
    "add_command", "add_overwrite_option", "finite_between", "input_error_message", "integer_at_least",
    "integer_between", "output_file", "print_json", "sanitized", "save_figure", "seed",
]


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
    shown = f"{maximum:g}" if float(f"{maximum:g}") == maximum else f"{maximum:,}"

    def parse(text: str):
        value = at_least(text)
        if value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {shown} ({why}), got {text!r}")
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


MAX_SEED = 2**32 - 1
"""The largest seed: every method and sampler accepts 0..2**32 - 1 (numpy's legacy seeding
stops there, torch's ``manual_seed`` at 2**64 - 1; a larger seed made SMC and importance
sampling fail where enumeration did not)."""

seed = integer_between(0, MAX_SEED, "the range every method's random numbers accept")
"""An argparse type: a random seed, an integer 0..:data:`MAX_SEED`."""

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
"""The file types ``--plot`` writes (matplotlib picks the format from the suffix)."""


def output_file(default_suffix: str, suffixes: tuple, *, resumable: bool = False, sidecars: tuple = ()):
    """An argparse type: a file the command will write, checked before any work.

    The path gets ``default_suffix`` when it has none (``fig`` -> ``fig.png``), and the command
    writes and prints that path. Refused, with the reason: an existing directory, a suffix not
    in ``suffixes``, a folder that does not exist or cannot be written, a symbolic link, a
    special file (a device, a pipe: ``/dev/full``), a name too long for the file system (with
    the ``sidecars`` suffixes of the files written beside it). An existing file is refused after
    parsing unless ``--overwrite`` is given (:func:`main`), except for a ``resumable`` results
    table, which its writer checks against ``--resume``.
    """

    def parse(text: str) -> str:
        import os
        from pathlib import Path

        from ppl_ige.validation.output_files import check_output_path

        if not text.strip():
            raise argparse.ArgumentTypeError("needs a file name")
        given = Path(text).expanduser()
        path = given
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a directory, not a file to write")
        if path.suffix == "":
            path = path.with_name(path.name + default_suffix)
        try:
            for p in dict.fromkeys((given, path)):
                check_output_path(p, text, sidecars=sidecars, existing_ok=True)
        except InputFileError as e:
            reason = str(e).removeprefix(f"{text} ").removeprefix(f"{text}: ")
            raise argparse.ArgumentTypeError(reason) from None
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

    parse.writes_file = True
    parse.resumable = resumable
    return parse


_WRITING = {"overwrite": False}
"""How this run's writers treat an existing file (set by :func:`main` from ``--overwrite``)."""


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
        add_overwrite_option(p)
    p.add_argument("--json", action="store_true", help=json_help)
    return p


def add_overwrite_option(p) -> None:
    """``--overwrite`` (once per parser): replace existing output files."""
    if "--overwrite" not in p._option_string_actions:
        p.add_argument("--overwrite", action="store_true",
                       help="replace output files that exist (without it an existing file is refused)")


def save_figure(draw, path: str, *args, option: str = "--plot", **kwargs) -> None:
    """Draw a figure into ``path`` with ``draw(*args, path=tmp, **kwargs)`` on matplotlib's
    file backend, through a temporary file renamed onto ``path`` when complete
    (:func:`ppl_ige.validation.output_files.atomic_output`): a failed or interrupted drawing leaves nothing.

    :raises CliError: ``path`` is a symlink or special file, exists without ``--overwrite``,
        or cannot be written (the message names ``option`` and the file; a full disk says so).
    """
    import matplotlib

    from ppl_ige.validation.output_files import atomic_output

    matplotlib.use("Agg")
    try:
        with atomic_output(path, option, overwrite=_WRITING["overwrite"]) as tmp:
            try:
                draw(*args, path=tmp, **kwargs)
            finally:
                import matplotlib.pyplot as plt

                plt.close("all")
    except InputFileError as e:
        raise CliError(str(e)) from None


def print_json(obj) -> None:
    """Print ``obj`` as one JSON object on stdout (all or nothing: a result that is not finite
    is bad input, reported as :class:`CliError`)."""
    try:
        text = json.dumps(obj, allow_nan=False)
    except ValueError:
        message = "the result is not finite (NaN or infinity): check the input's values and units"
        raise CliError(message) from None
    sys.stdout.write(text + "\n")


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, with what the command left (``"12 finished rows kept in runs.csv: ..."``): raised
    by a command that keeps partial output, reported by :func:`main` as its ``interrupted:`` line."""


INTERRUPTED = "stopped before it finished; every output file is whole or absent (run it again to finish)"
"""The ``interrupted:`` line of a command stopped by Ctrl-C that keeps no partial output (its
figures are renamed into place only when complete)."""


def sanitized(message: str, limit: int = 80) -> str:
    """``message`` as one printable line: control characters and line breaks as spaces, and
    every quoted value longer than ``limit`` characters cut (a last defence: the readers quote
    a file's content only as :func:`ppl_ige.validation.csv_files.quoted_cell` allows)."""
    line = "".join(c if c.isprintable() else " " for c in str(message))
    return _shortened_quotes(" ".join(line.split()), limit)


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
    import errno

    if getattr(e, "errno", None) in (errno.ENOSPC, errno.EDQUOT):
        place = where or " the output (no file named by the system)"
        return f"cannot write{place}: no space left on the device: free space or write the output elsewhere"
    return f"cannot use{where}: {e.strerror or e}"
