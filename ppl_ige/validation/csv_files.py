"""Reading a CSV input file whole, with its limits, before any work.

Two shapes of CSV file are read: a table of numbers under a header of named columns (recorded
frames, targets, a start pose: :func:`read_number_table`), and rows of text cells the caller
parses (people's judgments: :func:`read_csv_rows`). Both refuse, in one
:class:`~ppl_ige.validation.InputFileError` line naming the file and the row: a missing,
unreadable or non-UTF-8 file, a file larger than ``max_bytes``, a cell longer than
``MAX_CELL_CHARS``, more rows than the format's limit, a row of the wrong length, and (for
numbers) a cell that is not a finite number.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from .errors import InputFileError
from .text_files import read_text

__all__ = ["read_csv_rows", "read_number_table", "number_cell", "MAX_CSV_BYTES", "MAX_CELL_CHARS"]

MAX_CSV_BYTES = 64 * 2**20
"""The largest CSV input read (64 MiB; the BToM judgments, the biggest, are about 1 MiB)."""
MAX_CELL_CHARS = 10_000
"""The longest cell (characters): no number or name of any format is near it."""


def read_csv_rows(
    path, what: str, max_rows: int | None = None, max_bytes: int = MAX_CSV_BYTES, too_many: str | None = None
) -> list[tuple[int, list[str]]]:
    """The non-blank rows of the CSV file ``path`` with their 1-based line numbers.

    :param what: what the file is, for the message (``"--observations"``).
    :param max_rows: the most rows (header included) the format allows; None: no limit.
    :param too_many: the message's reason past ``max_rows`` (default "more than N rows").
    :raises InputFileError: the file cannot be read, is too large, is not UTF-8, has a cell
        longer than :data:`MAX_CELL_CHARS` or bad quoting, or has more than ``max_rows`` rows.
    """
    path = Path(path)
    where = f"{what} {path}"
    text = read_text(path, where, max_bytes, "CSV")
    if "\x00" in text:
        raise InputFileError(f"{where} is not text (it holds NUL bytes)")
    rows = []
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        for row in reader:
            if any(len(c) > MAX_CELL_CHARS for c in row):
                raise InputFileError(
                    f"{where}: line {reader.line_num} has a cell of more than {MAX_CELL_CHARS:,} characters"
                )
            if row:  # a blank line is skipped; a row of empty cells is a frame where tracking was lost
                rows.append((reader.line_num, row))
                if max_rows is not None and len(rows) > max_rows:
                    raise InputFileError(f"{where}: {too_many or f'more than {max_rows:,} rows'}")
    except csv.Error as e:
        reason = (
            f"a cell of more than {csv.field_size_limit():,} characters"
            if "field larger" in str(e)
            else str(e)
        )
        raise InputFileError(f"{where}: line {reader.line_num}: {reason}") from None
    return rows


def number_cell(cell: str, where: str) -> float:
    """A CSV cell as a finite number.

    :raises InputFileError: naming ``where``, for text or a non-finite number.
    """
    try:
        value = float(cell)
    except ValueError:
        raise InputFileError(f"{where}: {cell.strip()[:40]!r} is not a number") from None
    if not math.isfinite(value):
        raise InputFileError(f"{where}: {cell.strip()!r} is not finite")
    return value


def read_number_table(
    path, columns, what: str, max_rows: int, limit: str, missing_ok: bool = True
) -> np.ndarray:
    """A CSV file of numbers under a header naming ``columns`` (case and spaces ignored).

    :param columns: the header's names, in order.
    :param max_rows: the most data rows; ``limit`` says why (for the message, e.g. "the scene's
        120 frames").
    :param missing_ok: empty or ``nan`` cells are read as NaN (a frame where tracking was lost).
    :returns: (rows, len(columns)) float64, NaN where a cell is missing.
    :raises InputFileError: a :func:`read_csv_rows` problem, no header or the wrong one, too many
        rows, a row of the wrong length, a cell that is not a finite number, or no row at all.
    """
    where = f"{what} {path}"
    rows = read_csv_rows(path, what, max_rows=max_rows + 1, too_many=f"more rows than {limit}")
    want = ",".join(columns)
    if not rows:
        raise InputFileError(f"{where}: empty file (expected a header {want})")
    header = [c.strip().lower() for c in rows[0][1]]
    if header != [c.lower() for c in columns]:
        raise InputFileError(f"{where}: the header must be {want}, got {','.join(rows[0][1])[:200]}")
    body = rows[1:]
    if len(body) > max_rows:
        raise InputFileError(f"{where}: {len(body)} rows, more than {limit}")
    out = np.full((len(body), len(columns)), np.nan)
    for i, (line, row) in enumerate(body):
        if len(row) != len(columns):
            raise InputFileError(f"{where}: line {line} has {len(row)} cells, expected {len(columns)}")
        for j, cell in enumerate(row):
            if missing_ok and cell.strip().lower() in ("", "nan"):
                continue
            out[i, j] = number_cell(cell, f"{where}: line {line}, column {columns[j]}")
    if not len(body):
        raise InputFileError(f"{where}: no rows under the header")
    return out
