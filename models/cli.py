"""The ``ppl-ige`` command: a registry to which each model family adds its command.

Each family's package has a module ``command`` exposing ``register(subparsers)``, which
makes its parser with :func:`~ppl_ige.models.common.cli_support.add_command` (so ``--seed``,
``--json`` and ``--plot`` read and behave the same in every command) and sets ``func`` (a
callable taking the parsed ``args`` and returning an exit status). A command module imports its
heavy dependencies inside ``func``, so ``ppl-ige --help`` stays fast. The pieces the commands
share (:class:`~ppl_ige.models.common.cli_support.CliError`, the option types, JSON printing,
figures) are in the leaf module :mod:`ppl_ige.models.common.cli_support`, which the command
modules import; none imports this module back.

Contract: bad input raises ``CliError`` (or ``argparse`` rejects it); the command then
exits with status 2 and a one-line message on stderr, never a traceback. ``--json`` prints
one JSON object on stdout, all or nothing. Ctrl-C (``SIGINT``) ends any command with one
``interrupted:`` line and exit status 130, from the first line of project code
(:mod:`ppl_ige.command_start`) to the last; the files it writes are left complete or absent
(figures and tables are renamed from a finished temporary file; a batch keeps its finished
rows, which ``--resume`` continues).

Every file a command writes is an ``output_file`` option: refused before any work when it is a
symbolic link, a special file (``/dev/full``) or, without ``--overwrite``, an existing file
(:func:`ppl_ige.validation.output_files.check_output_path`).

Every command runs with one torch intra-op thread (``ppl_ige.threads.torch_threads(1)``):
the models' tensors are small, and there threads cost more than they give.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import warnings

from ppl_ige.command_start import AS_COMMAND as _AS_COMMAND  # its SIGINT handler ran first (ppl_ige/__init__)
from ppl_ige.deprecation import renamed_exports
from ppl_ige.validation.errors import InputFileError, LimitError

from .common import cli_support as _support

FAMILIES = ("reaching", "parking", "btom", "grid_games", "coordination", "manipulation", "batch", "fit")
"""The model families whose ``ppl_ige.models.<family>.command`` modules register a command."""

_MOVED = frozenset({
    "CliError", "Interrupted", "INTERRUPTED", "INPUT_ERRORS", "MAX_SEED", "FIGURE_SUFFIXES", "add_command",
    "add_overwrite_option", "finite_between", "input_error_message", "integer_at_least", "integer_between",
    "output_file", "print_json", "sanitized", "save_figure", "seed", "_Parser", "_WRITING",
})
"""Names that moved to :mod:`ppl_ige.models.common.cli_support` (issue 29): still read here, with a
``DeprecationWarning`` naming the new place, for one release (docs/changelog.md)."""


__getattr__ = renamed_exports(__name__, {name: f"{_support.__name__}.{name}" for name in _MOVED}, globals())


def build_parser() -> argparse.ArgumentParser:
    """The ``ppl-ige`` parser, with every family's command registered."""
    parser = _support._Parser(prog="ppl-ige", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_support._Parser, metavar="COMMAND")
    for family in FAMILIES:
        importlib.import_module(f"ppl_ige.models.{family}.command").register(sub)
    return parser


def main(argv=None) -> int:
    """Run the command of ``argv`` (default ``sys.argv[1:]``) and return its exit status: 0, or
    2 with one ``error:`` line on stderr, or 130 with one ``interrupted:`` line after Ctrl-C.
    Warnings raised while the command runs (an iLQG plan that stopped short, say) are held and
    printed after it succeeds, one ``warning:`` line each, so a refused input still answers
    with exactly one line."""
    previous = None
    try:
        try:
            previous = signal.signal(signal.SIGINT, signal.default_int_handler)
        except ValueError:  # not the main thread: leave the handler alone
            pass
        return _main(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt as e:
        if previous is not None:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the line short
        said = str(e) if isinstance(e, _support.Interrupted) and str(e) else _support.INTERRUPTED
        print(f"interrupted: Ctrl-C: {_support.sanitized(said)}", file=sys.stderr)
        if _AS_COMMAND:
            _quiet_exit()
        return 130
    finally:
        if previous is not None:
            # The command's process only exits after main: Ctrl-C then has nothing left to stop.
            signal.signal(signal.SIGINT, signal.SIG_IGN if _AS_COMMAND else previous)


def _quiet_exit() -> None:
    """After the ``interrupted:`` line, send what the interpreter's exit prints (a Dask cluster
    torn down mid-start reports from its ``atexit`` hook) to ``os.devnull``: the line is the
    command's last word."""
    try:
        sys.stderr.flush()
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
    except OSError:
        pass


def _main(argv: list) -> int:
    held: list = []
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            names = ", ".join(_commands(parser))
            raise _support.CliError(f"{parser.prog}: a command is required: one of {names} "
                                    "(ppl-ige --help lists them)")
        from ppl_ige.threads import torch_threads

        from .cli_checks import check_existing_outputs, warn_unused_options

        check_existing_outputs(parser, args)
        with torch_threads(1), warnings.catch_warnings(record=True) as held:
            warnings.simplefilter("always")
            warn_unused_options(parser, argv, args)
            status = args.func(args)
        _print_warnings(held)
    except _support.CliError as e:
        return _refuse(str(e))
    except BrokenPipeError:
        return 0
    except _support.INPUT_ERRORS as e:
        return _refuse(_support.input_error_message(e))
    except (InputFileError, LimitError) as e:
        return _refuse(str(e))
    return 0 if status is None else int(status)


def _refuse(message: str) -> int:
    """Print the one ``error:`` line (:func:`sanitized`) and return 2."""
    print(f"error: {_support.sanitized(message)}", file=sys.stderr)
    return 2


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


if __name__ == "__main__":
    from ppl_ige.models.cli import main as installed_main  # one registry and one set of handlers, not two

    sys.exit(installed_main())
