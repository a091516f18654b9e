"""Where the BToM data live, and loading both experiments' files.

The food-truck and food-cart stimuli, Experiment 1's percept model, the reference
predictions and people's judgments (Baker, Jara-Ettinger, Saxe & Tenenbaum 2017, public
release clbaker/BToM, converted by ``ppl-ige data fetch``: :mod:`.fetch`) stay outside the
repository. They are found, in order, at

1. the directory a user names (``--data DIR`` on the command line),
2. the environment variable ``PPL_IGE_DATA``,
3. the user's data directory, where ``ppl-ige data fetch`` puts them
   (:func:`user_data_dir`: ``platformdirs.user_data_path("ppl_ige") / "btom"``).

Every file goes through one reader (:func:`read_json`), whose errors are one line naming
the file: :class:`DataNotFound` for a missing file, ``ValueError`` for one that is not JSON
(e.g. truncated). Nothing is cached: a caller that reuses the data keeps the object that
:func:`load_exp1` or :func:`load_exp2` returned.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

__all__ = ["find_data_dir", "user_data_dir", "DataNotFound", "read_json", "load_exp1", "Exp1Data",
           "load_exp2", "Exp2Data", "load_people", "load_motion_heuristic", "ANALYSED_EXCLUDED",
           "exp2_in_release_order", "check_people", "parse_scale"]

ENV_VAR = "PPL_IGE_DATA"
EXP1_FILES = ("exp1_stimuli.json", "exp1_percepts.json", "exp1_reference_predictions.json")
EXP2_FILES = ("exp2_stimuli.json", "exp2_reference_predictions.json")
PEOPLE_FILES = {1: "exp1_people.csv", 2: "exp2_people.csv"}
MOTION_HEURISTIC_FILES = {1: "exp1_motion_heuristic.json", 2: "exp2_motion_heuristic.json"}
ANALYSED_EXCLUDED = (11, 12, 22, 71, 72)
"""Experiment 1 scenarios the authors left out of the analysis (flagged irrational)."""
RATING_SCALES = {1: (1.0, 7.0), 2: (0.0, 10.0)}
"""Each experiment's rating scale (lowest, highest): Experiment 1's desires and beliefs 1..7,
Experiment 2's cart arrangements 0..10 (Baker et al. 2017, Methods)."""
SCENARIO_COUNTS = {1: 78, 2: 19}
"""The scenarios of each experiment, numbered 1..N: a judgments file must rate every one."""


class DataNotFound(FileNotFoundError):
    """None of the places the BToM data may live holds them, or a file is missing."""


def user_data_dir() -> Path:
    """Where ``ppl-ige data fetch`` stores the data by default: the user's data directory for
    ppl_ige (platformdirs; e.g. ``~/.local/share/ppl_ige/btom`` on Linux)."""
    import platformdirs

    return platformdirs.user_data_path("ppl_ige") / "btom"


def _looks_like_btom(path: Path) -> bool:
    return path.is_dir() and any((path / f).is_file() for f in EXP1_FILES + EXP2_FILES[:1])


def find_data_dir(explicit: str | os.PathLike | None = None) -> Path:
    """The BToM data directory: ``explicit``, else ``$PPL_IGE_DATA``, else :func:`user_data_dir`.

    An explicit directory or environment variable that does not hold the files is an error
    (never silently replaced by the default).

    :param explicit: a directory the user named (``--data DIR``), or None.
    :returns: the directory, resolved.
    :raises DataNotFound: with a message naming every place that was tried.
    """
    if explicit is not None:
        path = Path(explicit).expanduser()
        if _looks_like_btom(path):
            return path.resolve()
        raise DataNotFound(f"no BToM data in --data {path} (expected {EXP1_FILES[0]} and friends there)")
    env = os.environ.get(ENV_VAR)
    if env:
        path = Path(env).expanduser()
        if _looks_like_btom(path):
            return path.resolve()
        raise DataNotFound(f"no BToM data in ${ENV_VAR}={path} (expected {EXP1_FILES[0]} and friends there)")
    path = user_data_dir()
    if _looks_like_btom(path):
        return path.resolve()
    raise DataNotFound(
        f"BToM data not found in {path}: run `ppl-ige data fetch` (downloads the authors' release "
        f"clbaker/BToM and converts it), or pass --data DIR, or set ${ENV_VAR}"
    )


def read_json(path: str | os.PathLike, needed_by: str = "") -> dict:
    """One data file, parsed and checked whole against its format's schema
    (:data:`.data.checks.DATA_FILE_SCHEMAS`, by file name, and
    :func:`.data.checks.check_cross_references`) before any model reads it. A file of another
    name is only read strictly (no NaN, Infinity or repeated keys).

    :param path: the file.
    :param needed_by: what needs it, for the message of a missing file (e.g. "Experiment 2
        needs exp2_stimuli.json, exp2_reference_predictions.json").
    :returns: the parsed JSON object.
    :raises DataNotFound: (one line, naming the file) if it does not exist.
    :raises ValueError: (one line, naming the file and the field:
        :class:`~ppl_ige.validation.InputFileError`) if it is not valid JSON, e.g. truncated, or
        not of its format (a key missing, a value of the wrong type or out of range, a list
        cut short).
    """
    from ppl_ige.validation import read_json_file

    from .checks import DATA_FILE_SCHEMAS, check_cross_references

    path = Path(path)
    if not path.is_file():
        raise DataNotFound(f"{path} is missing" + (f" ({needed_by})" if needed_by else ""))
    where = f"data file {path}"
    document = read_json_file(path, DATA_FILE_SCHEMAS.get(path.name), "data file")
    check_cross_references(path.name, document, where)
    return document


def _load(cls, data_dir, names: tuple, experiment: int):
    """``cls`` of the parsed files ``names`` in the data directory, then ``directory=``."""
    directory = find_data_dir(data_dir)
    needed_by = f"Experiment {experiment} needs {', '.join(names)}"
    return cls(*(read_json(directory / name, needed_by) for name in names), directory=directory)


def _model_key(model: str) -> str:
    """A model name as the reference files spell it ("true-belief" -> "true_belief")."""
    return model.replace("-", "_")


def _beta_index(reference: dict, beta: float, name: str) -> int:
    betas = reference["beta_values"]
    matches = [i for i, b in enumerate(betas) if abs(b - beta) < 1e-9]
    if not matches:
        raise KeyError(f"no reference predictions at beta {beta} in {name}; the file has {betas}")
    return matches[0]


@dataclass(frozen=True)
class Exp1Data:
    """Experiment 1's three files, parsed.

    :param stimuli: ``exp1_stimuli.json`` (grid, ``world_sets`` = wall layouts, ``scenarios``).
    :param percepts: ``exp1_percepts.json``; ``percepts["world_sets"][layout][obs][cell][world]``.
    :param reference: ``exp1_reference_predictions.json``;
        ``reference["models"][name][quantity][beta_index][scenario_index][k]``.
    :param directory: where they were read from.
    """

    stimuli: dict
    percepts: dict
    reference: dict
    directory: Path

    @property
    def scenarios(self) -> list[dict]:
        """The 78 scenario entries of the stimuli file, in file order."""
        return self.stimuli["scenarios"]

    def scenario(self, scenario_id: int) -> dict:
        """The stimuli entry of one scenario.

        :raises KeyError: for an unknown id (one line, naming the known range).
        """
        for s in self.scenarios:
            if s["id"] == scenario_id:
                return s
        ids = [s["id"] for s in self.scenarios]
        raise KeyError(f"unknown scenario {scenario_id}: Experiment 1 has ids {min(ids)}..{max(ids)}")

    @property
    def analysed_ids(self) -> list[int]:
        """The 73 scenarios the authors analysed (all but the 5 flagged irrational)."""
        return [s["id"] for s in self.scenarios if s["id"] not in ANALYSED_EXCLUDED]

    def reference_predictions(self, model: str, beta: float) -> dict:
        """The authors' predictions for one model at one of their betas.

        :param model: "btom", "true-belief" or "no-cost" (or the file's "true_belief", "no_cost").
        :param beta: one of the file's 20 betas.
        :returns: {"desire": (78, 3) list, "belief": (78, 3) list}, scenario index = id - 1.
        :raises KeyError: if the file has no predictions at ``beta``.
        """
        i = _beta_index(self.reference, beta, EXP1_FILES[2])
        m = self.reference["models"][_model_key(model)]
        return {"desire": m["desire"][i], "belief": m["belief"][i]}


@dataclass(frozen=True)
class Exp2Data:
    """Experiment 2's two files, parsed.

    :param stimuli: ``exp2_stimuli.json`` (grid, worlds, agent priors, scenarios).
    :param reference: ``exp2_reference_predictions.json``;
        ``reference["models"][name][beta_index][scenario_index][arrangement]``.
    :param directory: where they were read from.
    """

    stimuli: dict
    reference: dict
    directory: Path

    def reference_predictions(self, model: str, beta: float) -> list:
        """The authors' posterior over the 6 rated arrangements, (19, 6) nested lists.

        :param model: "btom", "true-belief" or "no-cost" (or the file's "true_belief", "no_cost").
        :param beta: one of the file's 20 betas.
        :raises KeyError: if the file has no predictions at ``beta``.
        """
        i = _beta_index(self.reference, beta, EXP2_FILES[1])
        return self.reference["models"][_model_key(model)][i]


def load_exp1(data_dir: str | os.PathLike | None = None) -> Exp1Data:
    """Read Experiment 1's stimuli, percepts and reference predictions.

    :param data_dir: the data directory (default: see :func:`find_data_dir`).
    :raises DataNotFound: no data directory, or one of the three files is missing.
    :raises ValueError: a file is not valid JSON.
    """
    return _load(Exp1Data, data_dir, EXP1_FILES, 1)


def load_exp2(data_dir: str | os.PathLike | None = None) -> Exp2Data:
    """Read Experiment 2's stimuli and reference predictions (``data_dir`` and the errors as for
    :func:`load_exp1`, the two files in place of three)."""
    return _load(Exp2Data, data_dir, EXP2_FILES, 2)


def load_people(experiment: int, data_dir: str | os.PathLike | None = None,
                path: str | os.PathLike | None = None, scale: tuple | None = None):
    """People's judgments of one experiment, in the long CSV format (:mod:`.data.judgments`), checked
    before any model runs (:func:`check_people`).

    :param experiment: 1 or 2.
    :param data_dir: the data directory (default: see :func:`find_data_dir`), holding
        ``exp1_people.csv`` / ``exp2_people.csv`` as ``ppl-ige data fetch`` writes them.
    :param path: a CSV of one's own instead (e.g. a replication's).
    :param scale: (lowest, highest) of the scale one's own ratings used (default the
        experiment's, :data:`RATING_SCALES`); ratings on another scale are mapped linearly onto
        the experiment's, so the comparison's normalization (the scale's bottom subtracted)
        means what it means for the release.
    :returns: :class:`.data.judgments.People`.
    :raises DataNotFound: no such file (one line, saying how to get one).
    :raises ValueError: a file that is not in the format, or of the other experiment, or that
        fails :func:`check_people`.
    """
    from .judgments import read_people_csv

    if path is None:
        path = find_data_dir(data_dir) / PEOPLE_FILES[experiment]
        if not Path(path).is_file():
            raise DataNotFound(f"{path} is missing (people's judgments): run `ppl-ige data fetch` "
                               "or pass --people FILE.csv")
    elif not Path(path).exists():
        raise DataNotFound(f"--people {path}: no such file")
    elif not Path(path).is_file():
        raise ValueError(f"--people {path} is not a regular file (a folder, a device or a pipe): name a file "
                         "on disk")
    people = read_people_csv(path)
    if people.experiment != experiment:
        raise ValueError(f"{path} holds Experiment {people.experiment}'s judgments, "
                         f"not Experiment {experiment}'s")
    return check_people(people, path, scale)


def parse_scale(text: str) -> tuple[float, float]:
    """``"LOW:HIGH"`` (``"1:7"``) as (low, high), finite with low < high.

    :raises ValueError: (one line) anything else.
    """
    import math

    parts = str(text).split(":")
    try:
        low, high = (float(p) for p in parts) if len(parts) == 2 else (math.nan, math.nan)
    except ValueError:
        low = high = math.nan
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ValueError(f"a rating scale is LOW:HIGH with LOW < HIGH, like 1:7, got {str(text)[:40]!r}")
    return low, high


def check_people(people, path, scale: tuple | None = None):
    """People's judgments checked before any model runs, on the experiment's scale.

    Checks, each a one-line ``ValueError`` naming the file: every scenario 1..N of the
    experiment rated (:data:`SCENARIO_COUNTS`: ``--compare-people`` reproduces the paper's
    measure, an r over the whole design with a bootstrap over its scenarios, so a subset is
    refused here with a pointer to the fit, :mod:`ppl_ige.models.btom.fit`, which takes any
    subset and reports the scenarios it used); every rating on the scale (the declared
    ``scale``, else :data:`RATING_SCALES`); ratings that vary (a correlation with all-equal
    ratings is undefined); for a quantity rated as a distribution (Experiment 1's beliefs,
    Experiment 2's arrangements), every scenario with a mean above the scale's bottom (its
    normalized judgment divides by that).

    :param scale: (lowest, highest) of the ratings' own scale; when it is not the experiment's
        the ratings are mapped linearly onto it: ``r' = lo + (r - low) (hi - lo) / (high - low)``.
    :returns: ``people``, or a copy with the ratings on the experiment's scale.
    """
    import numpy as np

    from .judgments import People

    e = people.experiment
    lo, hi = RATING_SCALES[e]
    low, high = (lo, hi) if scale is None else (float(scale[0]), float(scale[1]))
    named = "the declared scale" if scale is not None else f"Experiment {e}'s scale"
    missing = sorted(set(range(1, SCENARIO_COUNTS[e] + 1)) - set(people.scenarios))
    if missing:
        raise ValueError(f"{path}: no ratings of scenario{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(map(str, missing[:10]))}{' ...' if len(missing) > 10 else ''}: "
                         f"Experiment {e} has scenarios 1..{SCENARIO_COUNTS[e]}, and the comparison with the "
                         "paper's needs each (`ppl-ige fit food-trucks --people FILE` fits any subset)")
    ratings = {}
    for q, r in people.ratings.items():
        r = np.asarray(r, dtype=float)
        bad = np.argwhere(np.isfinite(r) & ((r < low) | (r > high)))
        if len(bad):
            i, j, k = bad[0]
            raise ValueError(f"{path}: subject {people.subjects[i]}'s {q} rating of option {k + 1} in "
                             f"scenario {people.scenarios[j]} is {r[i, j, k]:g}, outside {named} "
                             f"{low:g}..{high:g}"
                             + ("" if scale is not None else " (pass your own with --people-scale LOW:HIGH)"))
        seen = r[np.isfinite(r)]
        if not len(seen):
            raise ValueError(f"{path}: every {q} rating is missing")
        if seen.min() == seen.max():
            raise ValueError(f"{path}: every {q} rating is {seen[0]:g}: a correlation with the models needs "
                             "ratings that vary")
        ratings[q] = lo + (r - low) * (hi - lo) / (high - low) if (low, high) != (lo, hi) else r
        if (e, q) in ((1, "belief"), (2, "world")):
            above = np.where(np.isfinite(ratings[q]), ratings[q] - lo, 0.0).sum(axis=0)  # (S, options)
            flat = np.flatnonzero(~(above > 0).any(-1))
            if len(flat):
                raise ValueError(f"{path}: every {q} rating of scenario {people.scenarios[flat[0]]} is at "
                                 f"the scale's bottom ({low:g}): its judgment, normalized over the options, "
                                 "is undefined")
    if all(ratings[q] is people.ratings[q] for q in ratings):
        return people
    frozen = {}
    for q, r in ratings.items():
        r = np.array(r)
        r.setflags(write=False)
        frozen[q] = r
    return People(experiment=e, ratings=frozen, scenarios=people.scenarios, options=people.options,
                  subjects=people.subjects)


def load_motion_heuristic(experiment: int, data_dir: str | os.PathLike | None = None,
                          stimuli: dict | None = None):
    """The authors' motion-heuristic predictions, in people's scenario order, or None where the
    data directory has none (an older copy).

    :param experiment: 1 or 2.
    :param stimuli: Experiment 2's parsed stimuli (their ``presentation_order`` reorders the
        model-order file into people's order); needed for experiment 2.
    :returns: quantity -> array: Experiment 1 ``desire``, ``belief`` (78, 3); Experiment 2
        ``world`` (19, 6).
    """
    import numpy as np

    path = find_data_dir(data_dir) / MOTION_HEURISTIC_FILES[experiment]
    if not path.is_file():
        return None
    raw = read_json(path)
    if experiment == 1:
        return {q: np.asarray(raw[q], dtype=float) for q in ("desire", "belief")}
    return {"world": exp2_in_release_order(raw["world"], stimuli)}


def exp2_in_release_order(predictions, stimuli: dict):
    """Experiment 2 predictions in the model's scenario order, rearranged into the release's
    (the order of :func:`.judgments.load_exp2_people`'s scenarios 1..19).

    :param predictions: (19, 6), row m-1 = model scenario m (``exp2_stimuli.json`` ``scenarios``).
    :param stimuli: the parsed ``exp2_stimuli.json`` (its ``presentation_order``).
    :returns: (19, 6), row r-1 = release scenario r.
    """
    import numpy as np

    predictions = np.asarray(predictions, dtype=float)
    rows = np.asarray(stimuli["presentation_order"]["csv_row_of_model_scenario"]) - 1
    out = np.empty_like(predictions)
    out[rows] = predictions
    return out
