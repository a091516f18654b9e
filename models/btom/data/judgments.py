"""People's judgments in Baker, Jara-Ettinger, Saxe & Tenenbaum (2017), "Rational quantitative
attribution of beliefs, desires and percepts in human mentalizing", Nature Human Behaviour 1:0064.

Two readers of the authors' public release (clbaker/BToM, data files only; never copied into this
repository) and one long CSV format for any lab's own data:

- :func:`load_exp1_people`: Experiment 1 (food trucks), ``BeliefDesireInference/data/human_data.mat``:
  16 subjects rated, for each of 78 scenarios, the agent's desire for each truck (K, L, M) and
  the agent's initial belief in each world (L, M or nothing behind the wall), on a 1..7 scale;
  0 in the file is a missing answer (subject 11 skipped 23 scenarios), read as NaN.
- :func:`load_exp2_people`: Experiment 2 (food carts), ``WhatisWhere/Data/carts.csv``: 176
  subjects rated, for each of 19 scenarios, each of the 6 cart arrangements w1..w6 on a 0..10
  scale. Scenario numbers are the release's (the row of ``carts-mean.csv``, the position within
  a subject's 19-row block), not the model's order; ``exp2_stimuli.json``'s
  ``presentation_order`` maps one to the other.

The long CSV format (:func:`write_people_csv`, :func:`read_people_csv`) has one row per rating::

    experiment,scenario,quantity,option,subject,rating
    1,1,desire,1,1,4
    1,1,belief,3,1,2

``experiment`` is 1 or 2; ``scenario`` and ``option`` are 1-based as in the paper and the
release; ``quantity`` is ``desire`` or ``belief`` (Experiment 1; options K, L, M and L, M,
nothing) or ``world`` (Experiment 2; options w1..w6); ``subject`` is any non-empty label;
``rating`` is a number, or empty for a missing answer. Every subject has a row for every
(quantity, scenario, option) of the file, once.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ppl_ige.validation import quoted_cell

__all__ = ["People", "OPTION_NAMES", "CSV_COLUMNS", "load_exp1_people", "load_exp2_people",
           "write_people_csv", "read_people_csv"]

OPTION_NAMES = {1: {"desire": ("K", "L", "M"), "belief": ("L", "M", "nothing")},
                2: {"world": ("w1", "w2", "w3", "w4", "w5", "w6")}}
"""The option names of each experiment's quantities, in the release's (and the model's) order."""
CSV_COLUMNS = ("experiment", "scenario", "quantity", "option", "subject", "rating")
EXP1_FILE = Path("BeliefDesireInference") / "data" / "human_data.mat"
EXP2_FILE = Path("WhatisWhere") / "Data" / "carts.csv"
EXP2_MEAN_FILE = Path("WhatisWhere") / "Data" / "carts-mean.csv"


@dataclass(frozen=True)
class People:
    """People's ratings in one experiment.

    :param experiment: 1 (food trucks) or 2 (food carts).
    :param ratings: quantity -> float array (subjects, scenarios, options), read-only; NaN is a
        missing answer.
    :param scenarios: the scenario numbers (1-based), one per scenario axis entry.
    :param options: quantity -> option names, one per option axis entry.
    :param subjects: the subject labels, one per subject axis entry.
    """

    experiment: int
    ratings: dict
    scenarios: tuple
    options: dict
    subjects: tuple

    def __post_init__(self):
        if set(self.ratings) != set(self.options):
            raise ValueError(f"ratings have quantities {sorted(self.ratings)}, "
                             f"options {sorted(self.options)}")
        for quantity, array in self.ratings.items():
            want = (len(self.subjects), len(self.scenarios), len(self.options[quantity]))
            if array.shape != want:
                raise ValueError(f"{quantity} ratings have shape {array.shape}, expected {want}")

    def mean(self, quantity: str) -> np.ndarray:
        """The mean rating over the subjects who answered, (scenarios, options)."""
        return np.nanmean(self.ratings[quantity], axis=0)


def _frozen(array) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def _subjects_last(array) -> np.ndarray:
    """A (options, scenarios, subjects) release array as (subjects, scenarios, options)."""
    return np.transpose(np.asarray(array, dtype=float), (2, 1, 0))


def _normalized_mean(ratings: np.ndarray, scale_min: float) -> np.ndarray:
    """The authors' summary of ratings of a distribution: mean over subjects, less the scale's
    bottom, normalized to sum 1 per scenario. (subjects, scenarios, options) -> (scenarios, options)."""
    shifted = np.nanmean(ratings, axis=0) - scale_min
    return shifted / shifted.sum(axis=1, keepdims=True)


def _check_means(name: str, computed: np.ndarray, stored: np.ndarray, path: Path, atol: float) -> None:
    worst = float(np.max(np.abs(computed - stored)))
    if not worst <= atol:
        raise ValueError(f"{path}: the {name} computed from the ratings differ from the file's stored "
                         f"means by up to {worst:.3g}; is this the authors' file?")


def load_exp1_people(release_dir: str | os.PathLike) -> People:
    """Experiment 1's ratings, from the release's ``human_data.mat``.

    The file's ``des_inf``/``bel_inf`` are (options 3, scenarios 78, subjects 16), 1..7, 0 =
    missing. The means are checked against the file's own: ``des_inf_mean`` (the mean desire
    rating) and ``bel_inf_mean_norm`` (the mean belief rating less 1, normalized per scenario).

    :param release_dir: the folder of the authors' release (holding ``BeliefDesireInference/``).
    :returns: :class:`People` with quantities ``desire`` and ``belief``, each (16, 78, 3).
    :raises FileNotFoundError: if the file is missing.
    :raises ValueError: if the computed means disagree with the stored ones (a wrong file).
    """
    from scipy.io import loadmat

    path = Path(release_dir) / EXP1_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing (Experiment 1's people's judgments)")
    mat = loadmat(path)
    ratings = {q: _subjects_last(mat[f"{q[:3]}_inf"]) for q in ("desire", "belief")}
    ratings = {q: np.where(r == 0, np.nan, r) for q, r in ratings.items()}
    _check_means("desire means", np.nanmean(ratings["desire"], axis=0), mat["des_inf_mean"].T, path, 1e-9)
    _check_means("normalized belief means", _normalized_mean(ratings["belief"], 1.0),
                 mat["bel_inf_mean_norm"].T, path, 1e-9)
    n_subjects, n_scenarios, _ = ratings["desire"].shape
    return People(experiment=1, ratings={q: _frozen(r) for q, r in ratings.items()},
                  scenarios=tuple(range(1, n_scenarios + 1)), options=dict(OPTION_NAMES[1]),
                  subjects=tuple(str(s) for s in range(1, n_subjects + 1)))


def load_exp2_people(release_dir: str | os.PathLike) -> People:
    """Experiment 2's ratings, from the release's ``carts.csv``.

    ``carts.csv`` has columns ``w1..w6,subject``, one row per (subject, scenario), each subject's
    19 rows together in the release's scenario order. The means are checked against
    ``carts-mean.csv`` (stored to 5 significant digits) where that file is present.

    :param release_dir: the folder of the authors' release (holding ``WhatisWhere/``).
    :returns: :class:`People` with quantity ``world``, (176, 19, 6), scenarios numbered 1..19 as
        the rows of ``carts-mean.csv``.
    :raises FileNotFoundError: if ``carts.csv`` is missing.
    :raises ValueError: for other columns, subjects with other than 19 contiguous rows, or means
        that disagree with ``carts-mean.csv``.
    """
    import pandas as pd

    path = Path(release_dir) / EXP2_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing (Experiment 2's people's judgments)")
    table = pd.read_csv(path)
    columns = list(OPTION_NAMES[2]["world"])
    if list(table.columns) != columns + ["subject"]:
        raise ValueError(f"{path}: expected columns {','.join(columns)},subject; "
                         f"got {','.join(map(str, table.columns))}")
    subjects = list(dict.fromkeys(table["subject"]))
    n_scenarios = len(table) // len(subjects)
    labels = table["subject"].to_numpy()
    blocks = labels.reshape(len(subjects), -1) if len(table) % len(subjects) == 0 else None
    if blocks is None or not (blocks == blocks[:, :1]).all():
        raise ValueError(f"{path}: each subject's rows must form one block of equal length")
    ratings = table[columns].to_numpy(dtype=float).reshape(len(subjects), n_scenarios, len(columns))
    mean_path = Path(release_dir) / EXP2_MEAN_FILE
    if mean_path.is_file():
        _check_means("mean ratings", ratings.mean(axis=0), pd.read_csv(mean_path)[columns].to_numpy(float),
                     mean_path, 1e-4)
    return People(experiment=2, ratings={"world": _frozen(ratings)},
                  scenarios=tuple(range(1, n_scenarios + 1)), options=dict(OPTION_NAMES[2]),
                  subjects=tuple(str(s) for s in subjects))


def _format_rating(value: float) -> str:
    if math.isnan(value):
        return ""
    return str(int(value)) if value.is_integer() and abs(value) < 2**53 else repr(value)


def write_people_csv(people: People, path: str | os.PathLike) -> None:
    """Write ``people`` in the long CSV format (module docstring): one row per (quantity, scenario,
    option, subject), a missing answer as an empty rating. :func:`read_people_csv` reads it back
    exactly."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for quantity, array in people.ratings.items():
            for j, scenario in enumerate(people.scenarios):
                for k in range(array.shape[2]):
                    for i, subject in enumerate(people.subjects):
                        writer.writerow([people.experiment, scenario, quantity, k + 1, subject,
                                         _format_rating(float(array[i, j, k]))])


def _parse_int(text: str, column: str, where: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{where}: {column} {quoted_cell(text)} is not an integer") from None


def _parse_rating(text: str, where: str) -> float:
    if text.strip() == "":
        return float("nan")
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{where}: rating {quoted_cell(text)} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{where}: rating {quoted_cell(text)} is not a finite number (leave it empty if "
                         "missing)")
    return value


def _parse_row(row: dict, where: str) -> tuple:
    """One CSV row as ``(experiment, quantity, scenario, option, subject, rating)``."""
    experiment = _parse_int(row["experiment"], "experiment", where)
    if experiment not in OPTION_NAMES:
        raise ValueError(f"{where}: experiment {experiment} is not 1 or 2")
    quantity = row["quantity"].strip()
    if quantity not in OPTION_NAMES[experiment]:
        raise ValueError(f"{where}: quantity {quoted_cell(quantity)} is not one of "
                         f"{', '.join(OPTION_NAMES[experiment])} (Experiment {experiment})")
    scenario = _parse_int(row["scenario"], "scenario", where)
    option = _parse_int(row["option"], "option", where)
    n_options = len(OPTION_NAMES[experiment][quantity])
    if scenario < 1 or not 1 <= option <= n_options:
        raise ValueError(f"{where}: scenario must be >= 1 and option 1..{n_options}, "
                         f"got {scenario}, {option}")
    subject = row["subject"].strip()
    if not subject:
        raise ValueError(f"{where}: empty subject")
    return experiment, quantity, scenario, option, subject, _parse_rating(row["rating"], where)


MAX_JUDGMENT_ROWS = 1_000_000
"""The most rows a judgments file may have (the release's largest, Experiment 2's, has 20,064)."""


def _read_rows(path: Path) -> dict:
    """The file's ratings, ``{(quantity, scenario, option, subject): rating}``, and its experiment."""
    from ppl_ige.validation import read_csv_rows

    rows = read_csv_rows(path, "people's judgments", max_rows=MAX_JUDGMENT_ROWS,
                         too_many=f"more than {MAX_JUDGMENT_ROWS:,} rows of ratings")
    fieldnames = [c.strip() for c in rows[0][1]] if rows else []
    missing = [c for c in CSV_COLUMNS if c not in fieldnames]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)} (need {','.join(CSV_COLUMNS)})")
    cells, experiments = {}, set()
    for line, cells_of_row in rows[1:]:
        where = f"{path} line {line}"
        if len(cells_of_row) != len(fieldnames):
            raise ValueError(f"{where}: expected {len(fieldnames)} fields, got {len(cells_of_row)}")
        row = dict(zip(fieldnames, cells_of_row))
        experiment, *key, rating = _parse_row(row, where)
        experiments.add(experiment)
        if len(experiments) > 1:
            raise ValueError(f"{where}: one experiment per file, found {sorted(experiments)}")
        if tuple(key) in cells:
            raise ValueError(f"{where}: duplicate row for quantity {key[0]}, scenario {key[1]}, "
                             f"option {key[2]}, subject {quoted_cell(key[3])}")
        cells[tuple(key)] = rating
    if not cells:
        raise ValueError(f"{path}: no ratings")
    return {"experiment": experiments.pop(), "cells": cells}


def _check_complete(cells: dict, quantities: list, scenarios: list, subjects: list, experiment: int,
                    path: Path) -> None:
    """Raise unless every subject rated every (quantity, scenario, option) exactly once."""
    for q in quantities:
        for s in scenarios:
            for k in range(1, len(OPTION_NAMES[experiment][q]) + 1):
                for subject in subjects:
                    if (q, s, k, subject) not in cells:
                        who = quoted_cell(subject)
                        raise ValueError(f"{path}: ragged data: subject {who} has no row for "
                                         f"quantity {q}, scenario {s}, option {k}")


def read_people_csv(path: str | os.PathLike) -> People:
    """Read the long CSV format (module docstring).

    :param path: the file.
    :returns: :class:`People`, scenarios sorted, subjects in order of first appearance, each
        quantity (subjects, scenarios, options).
    :raises ValueError: (one line, naming the file and line) for a missing column, a non-numeric
        rating, an unknown experiment or quantity, an option out of range, a duplicate row, more
        than one experiment, or ragged data (a subject lacking a row the others have).
    """
    path = Path(path)
    parsed = _read_rows(path)
    experiment, cells = parsed["experiment"], parsed["cells"]
    quantities = [q for q in OPTION_NAMES[experiment] if any(key[0] == q for key in cells)]
    scenarios = sorted({key[1] for key in cells})
    subjects = list(dict.fromkeys(key[3] for key in cells))
    _check_complete(cells, quantities, scenarios, subjects, experiment, path)
    ratings = {}
    for q in quantities:
        n_options = len(OPTION_NAMES[experiment][q])
        ratings[q] = _frozen([[[cells[(q, s, k, subject)] for k in range(1, n_options + 1)]
                               for s in scenarios] for subject in subjects])
    return People(experiment=experiment, ratings=ratings, scenarios=tuple(scenarios),
                  options={q: OPTION_NAMES[experiment][q] for q in quantities}, subjects=tuple(subjects))
