"""Where the BToM data live, and loading Experiment 1's files.

The food-truck stimuli, percept model and reference predictions (Baker, Jara-Ettinger, Saxe
& Tenenbaum 2017, public release clbaker/BToM) stay outside the repository. They are found,
in order, at

1. the directory a user names (``--data DIR`` on the command line),
2. the environment variable ``PPL_IGE_DATA``,
3. ``../shared/data/btom`` beside the repository root (the parent of the ``ppl_ige``
   package directory for an editable install), or beside the current working directory.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import ppl_ige

__all__ = ["find_data_dir", "DataNotFound", "load_exp1", "Exp1Data", "ANALYSED_EXCLUDED"]

ENV_VAR = "PPL_IGE_DATA"
EXP1_FILES = ("exp1_stimuli.json", "exp1_percepts.json", "exp1_reference_predictions.json")
ANALYSED_EXCLUDED = (11, 12, 22, 71, 72)


class DataNotFound(FileNotFoundError):
    """None of the places the BToM data may live holds them."""


def _default_candidates() -> list[Path]:
    repo_root = Path(ppl_ige.__file__).resolve().parent.parent
    return [repo_root.parent / "shared" / "data" / "btom",
            Path.cwd().resolve().parent / "shared" / "data" / "btom"]


def _looks_like_btom(path: Path) -> bool:
    return path.is_dir() and any((path / f).is_file() for f in EXP1_FILES + ("exp2_stimuli.json",))


def find_data_dir(explicit: str | os.PathLike | None = None) -> Path:
    """The BToM data directory: ``explicit``, else ``$PPL_IGE_DATA``, else ``../shared/data/btom``
    beside the repository root (or beside the working directory).

    An explicit directory or environment variable that does not hold the files is an error
    (never silently replaced by the default).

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
    candidates = _default_candidates()
    for path in candidates:
        if _looks_like_btom(path):
            return path
    tried = " or ".join(str(p) for p in dict.fromkeys(candidates))
    raise DataNotFound(
        f"BToM data not found: pass --data DIR, or set ${ENV_VAR}, or put them at {tried} "
        "(get them from the authors' repository clbaker/BToM, folder BeliefDesireInference)"
    )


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
        return self.stimuli["scenarios"]

    def scenario(self, scenario_id: int) -> dict:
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
        """The authors' predictions at ``beta`` for ``model`` ("btom", "true_belief", "no_cost"):
        {"desire": (78, 3) list, "belief": (78, 3) list}, scenario index = id - 1."""
        betas = self.reference["beta_values"]
        matches = [i for i, b in enumerate(betas) if abs(b - beta) < 1e-9]
        if not matches:
            raise KeyError(f"no reference predictions at beta {beta}; the file has {betas}")
        m = self.reference["models"][model]
        return {"desire": m["desire"][matches[0]], "belief": m["belief"][matches[0]]}


def load_exp1(data_dir: str | os.PathLike | None = None) -> Exp1Data:
    """Read Experiment 1's stimuli, percepts and reference predictions (see :func:`find_data_dir`)."""
    directory = find_data_dir(data_dir)
    loaded = []
    for name in EXP1_FILES:
        path = directory / name
        if not path.is_file():
            raise DataNotFound(f"{path} is missing (Experiment 1 needs {', '.join(EXP1_FILES)})")
        with open(path) as fh:
            loaded.append(json.load(fh))
    return Exp1Data(*loaded, directory=directory)
