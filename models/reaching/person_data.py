"""A person's recordings as files: items, one recording, and a table of labelled demonstrations.

Formats (all CSV, units given by the caller: ``m``, ``cm`` or ``mm``):

- **items** (``--targets``): a header ``x,y,z`` or ``name,x,y,z`` (or ``item,x,y,z``: a first
  column of names), one row per item; the items' order is the goals' order.
- **a recording** (``--observations``): a header ``x,y,z``, one row per frame, empty or NaN
  cells where the hand was lost.
- **demonstrations** (``--demonstrations``): a header with at least ``file`` (a recording's
  path, relative to the table's folder) and ``item`` (the row of the items file it reaches
  for, 0-based; empty for a recording that is not a reach to an item, which is skipped),
  and optionally ``split`` (rows whose split differs from ``--split`` are skipped).

Plausibility (:func:`plausibility_problem`): a recording whose hand travels less than 2 cm or
more than 1.5 m from its start, or moves faster than 5 m/s between two frames, is not a reach
in the units and frame rate given (metres read as centimetres, a wrong ``--rate``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .person_scene import MAX_PERSON_FRAMES, UNITS

__all__ = [
    "Demonstration",
    "Demonstrations",
    "read_items",
    "read_recording",
    "read_demonstrations",
    "plausibility_problem",
    "MIN_TRAVEL_M",
    "MAX_TRAVEL_M",
    "MAX_SPEED_M_S",
    "MIN_FRAMES",
]

MIN_TRAVEL_M = 0.02
MAX_TRAVEL_M = 1.5
MAX_SPEED_M_S = 5.0
"""A hand moves at most about 3 m/s when a person reaches (a baseball pitch peaks near 20 m/s
at the hand, not at a table); 5 m/s between two frames is a sensor jump or wrong units/rate."""
MIN_FRAMES = 4
"""A recording needs at least this many seen frames: the start (up to three) and a movement."""
MAX_ITEMS = 64
MAX_DEMONSTRATIONS = 5000


class PersonDataError(ValueError):
    """A file of a person's data that cannot be used, with the file (and row) named."""


def _check_units(units: str) -> float:
    if units not in UNITS:
        raise PersonDataError(f"--units must be one of {sorted(UNITS)}, got {units!r}")
    return UNITS[units]


def read_items(path, units: str = "m") -> tuple[np.ndarray, tuple | None]:
    """The items of ``path`` in metres, (K, 3), and their names (or None).

    :raises PersonDataError: a bad header, a non-numeric cell, no item, or more than 64.
    """
    from ppl_ige.validation import InputFileError, number_cell, read_csv_rows

    scale = _check_units(units)
    where = f"--targets {path}"
    try:
        rows = read_csv_rows(
            path, "--targets", max_rows=MAX_ITEMS + 1, too_many=f"more than {MAX_ITEMS} items"
        )
    except InputFileError as e:
        raise PersonDataError(str(e)) from None
    if not rows:
        raise PersonDataError(f"{where}: empty file (expected a header x,y,z or name,x,y,z)")
    header = [c.strip().lower() for c in rows[0][1]]
    if header[-3:] != ["x", "y", "z"] or len(header) not in (3, 4):
        raise PersonDataError(f"{where}: the header must be x,y,z or name,x,y,z (a first column of names)")
    named = len(header) == 4
    names, points = [], []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise PersonDataError(f"{where}: line {line} has {len(row)} cells, expected {len(header)}")
        try:
            points.append([number_cell(c, f"{where}: line {line}") for c in row[-3:]])
        except InputFileError as e:
            raise PersonDataError(str(e)) from None
        names.append(row[0].strip() if named else None)
    if not points:
        raise PersonDataError(f"{where}: no item (a header and at least one row x,y,z)")
    return np.asarray(points) * scale, (tuple(names) if named else None)


def read_recording(path, units: str = "m", option: str = "--observations") -> np.ndarray:
    """One recording of ``path`` in metres, (n, 3), NaN rows where the hand was lost.

    :raises PersonDataError: a :func:`ppl_ige.validation.read_number_table` problem (with the
        file and line), more than :data:`MAX_PERSON_FRAMES` frames, or no seen frame.
    """
    from ppl_ige.validation import InputFileError, read_number_table

    scale = _check_units(units)
    try:
        y = read_number_table(
            path,
            ("x", "y", "z"),
            option,
            MAX_PERSON_FRAMES,
            f"the {MAX_PERSON_FRAMES} frames a person's recording may have",
        )
    except InputFileError as e:
        raise PersonDataError(str(e)) from None
    y[~np.isfinite(y).all(-1)] = np.nan  # a frame with one lost coordinate is lost
    if not np.isfinite(y).all(-1).any():
        raise PersonDataError(f"{option} {path}: no usable frame (every row has an empty or NaN cell)")
    return y * scale


def plausibility_problem(y_m, rate_hz: float, units: str) -> str | None:
    """Why a recording (metres) is not a reach at ``rate_hz`` in ``units``, or None.

    Too few seen frames; a hand that travels less than :data:`MIN_TRAVEL_M` or more than
    :data:`MAX_TRAVEL_M` from its start; a step between neighbouring seen frames faster than
    :data:`MAX_SPEED_M_S`.
    """
    seen = np.isfinite(y_m).all(-1)
    n_seen = int(seen.sum())
    if n_seen < MIN_FRAMES:
        return f"{n_seen} seen frames (a reach needs at least {MIN_FRAMES})"
    idx = np.flatnonzero(seen)
    p = y_m[idx]
    travel = float(np.linalg.norm(p - p[0], axis=-1).max())
    if travel < MIN_TRAVEL_M:
        return (
            f"the hand travels {100 * travel:.2g} cm at most: not a reach in {units} (metres read as "
            "centimetres?)"
        )
    if travel > MAX_TRAVEL_M:
        return f"the hand travels {travel:.3g} m: not a reach in {units} (centimetres read as metres?)"
    gaps = np.diff(idx) / rate_hz
    speed = float((np.linalg.norm(np.diff(p, axis=0), axis=-1) / gaps).max())
    if speed > MAX_SPEED_M_S:
        return (
            f"the hand moves {speed:.3g} m/s between two frames (more than {MAX_SPEED_M_S:g} m/s): wrong "
            f"--rate ({rate_hz:g} Hz) or --units ({units})?"
        )
    return None


@dataclass
class Demonstration:
    """One labelled recording: its file, its row of the table (1-based line), its item and frames."""

    file: str
    line: int
    item: int
    observed: np.ndarray


@dataclass
class Demonstrations:
    """The usable demonstrations and the skipped rows ``[{"file", "line", "reason"}]``."""

    usable: list
    skipped: list

    @property
    def items(self) -> np.ndarray:
        return np.asarray([d.item for d in self.usable], dtype=int)


def _column(header, name, where, required=True):
    if name in header:
        return header.index(name)
    if required:
        raise PersonDataError(f"{where}: no column {name!r} (the header has {header})")
    return None


# 82 lines: one pass over the table's rows, each refusal naming its file and row where it is found;
# split, the row number and the file would travel through every helper.
def read_demonstrations(
    path, n_items: int, units: str, rate_hz: float, split: str | None = None, progress: bool = False
) -> Demonstrations:
    """The demonstrations table ``path`` (module docstring) and its recordings, in metres.

    A row whose ``item`` is empty (not a reach to an item) or whose ``split`` differs from
    ``split`` is left out silently (that is the table's meaning); a recording that is too short
    or implausible (:func:`plausibility_problem`) is skipped with its reason.

    :raises PersonDataError: the table cannot be read; a row names a missing recording, an item
        outside ``0 .. n_items - 1`` or a non-integer item; a recording that cannot be read (its
        file and line named); or no usable demonstration at all.
    """
    from tqdm import tqdm

    from ppl_ige.validation import InputFileError, read_csv_rows

    where = f"--demonstrations {path}"
    try:
        rows = read_csv_rows(
            path,
            "--demonstrations",
            max_rows=MAX_DEMONSTRATIONS + 1,
            too_many=f"more than {MAX_DEMONSTRATIONS} recordings",
        )
    except InputFileError as e:
        raise PersonDataError(str(e)) from None
    if not rows:
        raise PersonDataError(f"{where}: empty file (expected a header with file and item)")
    header = [c.strip().lower() for c in rows[0][1]]
    i_file, i_item = _column(header, "file", where), _column(header, "item", where)
    i_split = _column(header, "split", where, required=split is not None)
    folder = Path(path).parent
    usable, skipped, seen_files = [], [], set()
    for line, row in tqdm(rows[1:], desc="reading demonstrations", disable=not progress, unit="file"):
        if len(row) != len(header):
            raise PersonDataError(f"{where}: line {line} has {len(row)} cells, expected {len(header)}")
        if split is not None and row[i_split].strip() != split:
            continue
        cell = row[i_item].strip()
        if cell == "":
            continue
        try:
            item = float(cell)
        except ValueError:
            item = math.nan
        if not (math.isfinite(item) and item == int(item)):
            raise PersonDataError(
                f"{where}: line {line}: item must be a row number of --targets (0-based), got {cell[:20]!r}"
            )
        if not 0 <= item < n_items:
            raise PersonDataError(
                f"{where}: line {line}: item {int(item)} is out of range: --targets has "
                f"{n_items} items (rows 0..{n_items - 1})"
            )
        name = row[i_file].strip()
        file = folder / name
        if not file.is_file():
            raise PersonDataError(
                f"{where}: line {line}: the recording {name[:200]} does not exist "
                f"(paths are relative to the table's folder {folder})"
            )
        if name in seen_files:
            raise PersonDataError(f"{where}: line {line}: the recording {name[:200]} is listed twice")
        seen_files.add(name)
        try:
            y = read_recording(file, units, option=f"{where}: line {line}: recording")
        except PersonDataError as e:
            skipped.append({"file": name, "line": line, "reason": str(e).split(": ", 1)[-1][:200]})
            continue
        problem = plausibility_problem(y, rate_hz, units)
        if problem is not None:
            skipped.append({"file": name, "line": line, "reason": problem})
            continue
        usable.append(Demonstration(name, line, int(item), y))
    if not usable:
        reasons = (
            f" ({len(skipped)} skipped, e.g. {skipped[0]['file']}: {skipped[0]['reason']})" if skipped else ""
        )
        chosen = f" with split {split!r}" if split is not None else ""
        raise PersonDataError(f"{where}: no usable reach to an item{chosen}{reasons}")
    return Demonstrations(usable, skipped)
