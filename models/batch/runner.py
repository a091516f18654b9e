"""What ``ppl-ige batch`` and ``ppl-ige sweep`` share: the cluster options, the results file
written as items finish, ``--resume``, and the summary.

A command builds its items (argument tuples of a module-level work function, with
:class:`ppl_ige.parallel.Shared` plans), their keys, and a function turning an item's
:class:`~ppl_ige.parallel.ItemResult` into rows; :func:`run_items` does the rest.

A results file is complete or absent: the cluster is reached before any file is made; a run
that fails or is interrupted before any row is finished removes the tables and their
``.run.json`` records it made (no header-only table that the next run would refuse); one
interrupted after some rows keeps them, and ``--resume`` continues it. ``--resume`` refuses a
table without its ``.run.json`` (the options it was written with cannot be compared).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..common.cli_support import CliError, Interrupted, add_overwrite_option, integer_at_least, output_file
from .placement import decides_itself, map_placed

__all__ = ["add_run_options", "Table", "run_items"]


def add_run_options(p, out_help: str) -> None:
    """``--out``, ``--resume``, ``--overwrite``, ``--scheduler`` and ``--workers``."""
    p.add_argument("--out", metavar="FILE.csv", required=True, type=results_file(),
                   help=f"{out_help} (.csv added when the name has none)")
    p.add_argument("--resume", action="store_true",
                   help="continue --out: skip the items already in it (the options must be the same)")
    add_overwrite_option(p)
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default "
                        "$DASK_SCHEDULER_ADDRESS, else an embedded local cluster)")
    p.add_argument("--workers", type=integer_at_least(0), metavar="N",
                   help="worker processes of the embedded cluster (default: one per core when the work "
                        "pays for their start, measured on the first items, else this process; 0: run in "
                        "this process, without Dask)")
    p.add_argument("--chunk", type=integer_at_least(1), default=1, metavar="N",
                   help="items per Dask task (default 1); Dask costs milliseconds a task, so short "
                        "items run faster in chunks of tens")


SIDE_FILES = (".run.json", ".tmp")
"""The suffixes of the files written beside a results table (its run record; the temporary file)."""


def results_file():
    """The argparse type of a results table (``--out``, ``--per-frame``):
    :func:`~ppl_ige.models.common.cli_support.output_file` of a ``.csv`` whose side files
    (:data:`SIDE_FILES`) fit the file system's names; an existing table is judged by ``--resume``
    and ``--overwrite`` when it is opened."""
    return output_file(".csv", (".csv",), resumable=True, sidecars=SIDE_FILES)


@dataclass
class Table:
    """A results file: where, its columns and key column, and ``rows(result) -> [dict]``."""

    path: str
    columns: Sequence[str]
    key: str
    rows: Callable


def _open(table: Table, run: dict, args, keep=None):
    from pathlib import Path

    from ppl_ige.parallel import ResultTable
    from ppl_ige.validation.output_files import write_failure

    path = Path(table.path)
    record = path.with_name(path.name + ".run.json")
    if args.resume and path.exists() and path.stat().st_size > 0 and not record.is_file():
        raise CliError(f"--resume: {path} has no {record.name} beside it (the options it was written "
                       "with), so its rows cannot be checked against this run's: rerun with --overwrite, or "
                       "another --out")
    try:
        return ResultTable(table.path, table.columns, table.key, run=run, resume=args.resume,
                           overwrite=args.overwrite, keep=keep)
    except ValueError as e:
        raise CliError(str(e)) from None
    except OSError as e:
        _remove(path.with_name(path.name + ".tmp"))
        raise CliError(str(write_failure(e, "--out", path))) from None


def _write(results, rows, path, option: str) -> None:
    """Append ``rows`` to a results table; a failed write is a :class:`CliError` naming the file."""
    from ppl_ige.validation.output_files import write_failure

    try:
        results.write_many(rows)
    except OSError as e:
        raise CliError(str(write_failure(e, option, path))) from None


def _close(results, path, option: str) -> None:
    """Close a results table; a failed final write is a :class:`CliError` naming the file."""
    from ppl_ige.validation.output_files import write_failure

    try:
        results.close()
    except OSError as e:
        raise CliError(str(write_failure(e, option, path))) from None


def _remove(*paths) -> None:
    """Remove the files ``paths`` where they exist."""
    import contextlib
    import os

    for p in paths:
        with contextlib.suppress(OSError):
            os.unlink(p)


def _discard_if_empty(*tables) -> int:
    """Remove each table (and its run record) of ``tables`` that holds no data row; the data
    rows of the first (the summary table), 0 if it was removed."""
    from pathlib import Path

    kept = []
    for t in tables:
        if t is None:
            continue
        path = Path(t.path)
        try:
            with open(path, encoding="utf-8") as f:
                rows = sum(1 for line in f if line.strip()) - 1
        except OSError:
            rows = 0
        if rows <= 0:
            _remove(path, path.with_name(path.name + ".run.json"), path.with_name(path.name + ".tmp"))
        kept.append(max(rows, 0))
    return kept[0] if kept else 0


def _client(args):
    from ppl_ige.parallel import connect

    if args.workers == 0:
        if args.scheduler:
            raise CliError("--workers 0 runs in this process; it excludes --scheduler")
        return None
    if args.workers is not None:
        from ppl_ige.validation import LimitError, check_memory

        try:
            check_memory("--workers", args.workers, WORKER_BYTES,
                         "a worker process (torch, MuJoCo and a model)")
        except LimitError as e:
            raise CliError(str(e)) from None
    return connect(args.scheduler, args.workers)


WORKER_BYTES = 600 * 2**20
"""Memory of one worker process of the embedded cluster: ``ppl-ige reach`` peaks at about 0.6 GB
(646 MB with 5,000 importance particles; torch, MuJoCo and the timed plans)."""


def run_items(args, command: str, work: Callable, items: Sequence, keys: Sequence[str], table: Table, *,
              run: dict, long: Table | None = None, kwargs: dict | None = None, desc: str = "items") -> dict:
    """Run the items not yet in ``table`` (all of them without ``--resume``), writing each
    one's rows as it finishes (``long``'s first: a crash between the two leaves no summary row
    without its long rows).

    :param run: the options that determine the results (checked by ``--resume``).
    :returns: the summary: command, out, items, skipped, ran, ok, errors, the first errors,
        the cluster (scheduler, workers), wall_s and s_per_item.
    """
    from contextlib import ExitStack

    from ppl_ige.parallel import describe, map_items

    run = {"command": command, **run}
    errors = []
    t0 = time.perf_counter()
    placed = decides_itself(args)        # no place named: measure, then this process or a cluster
    with ExitStack() as stack:
        cluster = None if placed else _client(args)   # reached before any file is made: a failure leaves none
        try:
            client = stack.enter_context(cluster) if cluster is not None else None
        except (ConnectionError, ValueError, OSError) as e:
            raise CliError(str(e).replace("workers applies", "--workers applies")) from None
        where = describe(client)
        main = side = None
        try:
            main = _open(table, run, args)
            stack.callback(_close, main, table.path, "--out")
            side = _open(long, run, args, keep=main.done) if long is not None else None
            if side is not None:
                stack.callback(_close, side, long.path, "--per-frame")
            todo = [(it, k) for it, k in zip(items, keys) if k not in main.done]

            def write(result):
                if result.error is not None:
                    errors.append({"key": result.key, "error": result.error})
                if side is not None:
                    _write(side, long.rows(result), long.path, "--per-frame")
                _write(main, table.rows(result), table.path, "--out")

            if placed:
                client = map_placed(work, [it for it, _ in todo], [k for _, k in todo], stack=stack,
                                    seed=args.seed, kwargs=kwargs or {}, on_result=write, desc=desc,
                                    chunk=args.chunk, command=command)
                where = describe(client)
            else:
                map_items(work, [it for it, _ in todo], keys=[k for _, k in todo], seed=args.seed,
                          client=client, kwargs=kwargs, on_result=write, progress=None, desc=desc,
                          chunk=args.chunk)
        except BaseException as e:
            _left_after_failure(stack, table, long, main, e)
            raise
    wall = time.perf_counter() - t0
    summary = {"command": command, "out": str(table.path)}
    if long is not None:
        summary["per_frame"] = str(long.path)
    return {**summary, "items": len(items), "skipped": len(items) - len(todo), "ran": len(todo),
            "ok": len(todo) - len(errors), "errors": len(errors), "first_errors": errors[:5],
            "scheduler": where["scheduler"], "workers": where["workers"], "wall_s": wall,
            "s_per_item": wall / len(todo) if todo else None}


def _left_after_failure(stack, table: Table, long: Table | None, main, e: BaseException) -> None:
    """After a failed or interrupted run: close the tables, remove those without a data row
    (and their run records); for Ctrl-C, raise
    :class:`~ppl_ige.models.common.cli_support.Interrupted` saying what is kept."""
    try:
        stack.close()
    except (CliError, OSError):          # the close's own write failed (a full disk): the first error stands
        pass
    if main is None:                     # the tables were never opened (or refused): nothing of ours
        return
    rows = _discard_if_empty(table, long)
    if isinstance(e, KeyboardInterrupt) and not isinstance(e, Interrupted):
        if not rows:
            raise Interrupted(f"no row had finished; {table.path} was not left") from None
        raise Interrupted(f"{rows} finished rows are kept in {table.path} (with its .run.json): run the same "
                          "command with --resume to finish the rest") from None


def print_summary(summary: dict, as_json: bool) -> int:
    """Print the summary (one JSON object with ``--json``) and return 0; items that failed are
    rows with their error (the table's ``error`` column) and one ``warning:`` line on stderr.

    :raises CliError: every item run failed (nothing was scored: bad input, one line, exit 2).
    """
    import sys

    from ..common.cli_support import CliError, print_json

    if summary["ran"] and summary["errors"] == summary["ran"]:
        first = summary["first_errors"][0]
        raise CliError(f"all {summary['ran']} items failed (the error column of {summary['out']}); the "
                       f"first, {first['key']}: {first['error']}")

    if as_json:
        print_json(summary)
    else:
        where = (f"{summary['workers']} workers at {summary['scheduler']}" if summary["scheduler"]
                 else "this process")
        print(f"{summary['command']}: {summary['ran']} items run ({summary['skipped']} already in "
              f"{summary['out']}), {summary['ok']} ok, {summary['errors']} failed; {summary['wall_s']:.1f} s "
              f"on {where}")
        for e in summary["first_errors"]:
            print(f"  {e['key']}: {e['error']}")
        if summary["errors"] > len(summary["first_errors"]):
            print(f"  ... and {summary['errors'] - len(summary['first_errors'])} more (the error column)")
    if summary["errors"]:
        print(f"warning: {summary['errors']} of {summary['ran']} items failed (the error column of "
              f"{summary['out']})", file=sys.stderr)
    return 0
