"""A results table written row by row as results arrive, so a crash keeps what is done and a
rerun resumes.

Each row is written and flushed when its item finishes. Beside the table, ``FILE.run.json``
records the options of the run that wrote it; ``resume=True`` checks them against the new
run's, keeps the rows that are whole (a crash can leave a torn last line), and reports
which keys are done, so the rerun skips them.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
from collections.abc import Iterable
from pathlib import Path

__all__ = ["ResultTable"]


RUN_RECORD_SCHEMA = {"type": "object", "description": "the run's options"}
"""The JSON Schema of a results file's run record (``<out>.run.json``): the options, as an object."""


class ResultTable:
    """A CSV with a fixed header and a key column, opened for appending rows.

    :param path: the CSV file.
    :param columns: the header.
    :param key: the column that names an item (one row per item, or several in a long table).
    :param run: the options that made these results (JSON-ready), written to ``FILE.run.json``.
    :param resume: continue an existing file: its header and run options must match; whole rows
        are kept and their keys are :attr:`done`.
    :param overwrite: replace an existing file (without ``resume``, an existing non-empty file
        is refused: it may hold a long run's results).
    :param keep: with ``resume``, keep only rows whose key is in this set (a long table keeps
        the items its summary table has).
    :raises ValueError: (one line) an existing file without ``resume`` or ``overwrite``, or a
        file to resume with another header or other options; the table or its run record cannot
        be written (:class:`~ppl_ige.validation.InputFileError`, naming the file).
    """

    def __init__(self, path, columns: Iterable[str], key: str, *, run: dict | None = None,
                 resume: bool = False, overwrite: bool = False, keep: set | None = None):
        self.path = Path(path)
        self.columns = list(columns)
        if key not in self.columns:
            raise ValueError(f"ResultTable: the key column {key!r} is not among the columns")
        self.key = key
        self.run_path = self.path.with_name(self.path.name + ".run.json")
        self.run = run or {}
        self.done: set = set()
        exists = self.path.exists() and self.path.stat().st_size > 0
        if exists and not resume and not overwrite:
            raise ValueError(f"{self.path} exists: pass --resume to continue it, or --overwrite to start "
                             "again")
        rows = self._read_existing(keep) if exists and resume else []
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._write_start(rows, fresh=not (exists and resume))
        self._file = open(self.path, "a", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(self._file, fieldnames=self.columns, extrasaction="raise")

    def _write_start(self, rows: list, fresh: bool) -> None:
        """The run record, then the table's header and kept ``rows``, each written to a temporary
        file renamed into place (:func:`ppl_ige.validation.output_files.atomic_output`). When the
        record fails, the files found are left as they were; when the table fails after it, a
        ``fresh`` start leaves neither file (no header-only table, no stray run record beside
        another run's table), a resumed one the files it found (the record's options are the
        ones it already held).

        :raises ppl_ige.validation.InputFileError: a write failed (the message names the file).
        """
        from ppl_ige.validation.output_files import atomic_output

        recorded = False
        try:
            with atomic_output(self.run_path, "the run record", overwrite=True) as tmp:
                Path(tmp).write_text(json.dumps(self.run, indent=2, sort_keys=True) + "\n", encoding="utf-8")
            recorded = True
            with atomic_output(self.path, "the results table", overwrite=True) as tmp:
                with open(tmp, "w", newline="", encoding="utf-8") as f:
                    w = csv.writer(f)
                    w.writerow(self.columns)
                    w.writerows(rows)
        except BaseException:
            if fresh and recorded:  # the new record beside an old table or none: remove both
                for left in (self.path, self.run_path):
                    with contextlib.suppress(OSError):
                        os.unlink(left)
            raise

    def _read_existing(self, keep) -> list[list[str]]:
        if self.run_path.exists():
            from ppl_ige.validation import read_json_file

            before = read_json_file(self.run_path, RUN_RECORD_SCHEMA, "--resume: the run record")
            changed = sorted(k for k in set(before) | set(self.run) if before.get(k) != self.run.get(k))
            if changed:
                k = changed[0]
                raise ValueError(f"--resume: {self.path} was written with other options ({k}: "
                                 f"{before.get(k)!r}, now {self.run.get(k)!r}); use another --out")
        with open(self.path, newline="", encoding="utf-8") as f:
            text = f.read()
        lines = list(csv.reader(text.splitlines(keepends=True)))
        if not lines or lines[0] != self.columns:
            raise ValueError(f"--resume: {self.path} has another header (not written by this command "
                             "with these options)")
        torn = not text.endswith("\n")
        body = lines[1:-1] if torn else lines[1:]
        rows = [r for r in body if len(r) == len(self.columns)]
        at = self.columns.index(self.key)
        rows = [r for r in rows if keep is None or r[at] in keep]
        self.done = {r[at] for r in rows}
        return rows

    def write(self, row: dict) -> None:
        """Append one row (a dict over the columns; missing cells are empty) and flush it."""
        self._writer.writerow({c: _cell(row.get(c)) for c in self.columns})
        self._file.flush()

    def write_many(self, rows: Iterable[dict]) -> None:
        """Append rows and flush once."""
        self._writer.writerows({c: _cell(r.get(c)) for c in self.columns} for r in rows)
        self._file.flush()

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return value
