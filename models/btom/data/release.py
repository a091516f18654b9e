"""Converting the authors' release (clbaker/BToM) into the JSON files ppl_ige reads.

The release (Baker, Jara-Ettinger, Saxe & Tenenbaum 2017, repository clbaker/BToM at
commit :data:`RELEASE_COMMIT`, laid out as in that repository) holds MATLAB ``.mat`` files.
:func:`convert_exp1` builds ``exp1_stimuli.json``, ``exp1_percepts.json`` and
``exp1_reference_predictions.json`` from them; :func:`convert_exp2` builds
``exp2_reference_predictions.json`` and ``exp2_stimuli.json`` (Experiment 2's stimuli exist in
the release only as MATLAB code, which :mod:`.cart_stimuli` encodes);
:func:`convert_people` turns people's judgments into the long CSV of :mod:`.data.judgments`
(``exp1_people.csv``, ``exp2_people.csv``); :func:`convert_motion_heuristic` the authors'
motion-heuristic predictions into ``exp1_motion_heuristic.json`` and
``exp2_motion_heuristic.json``. :func:`convert_release` is all of them, with a manifest
``RELEASE.json``. :func:`check_release` verifies every file read here against
:data:`RELEASE_SHA256` first; :func:`write_converted` writes the files atomically.

Numbers are rounded as the project's JSON files have them: model predictions to 5
decimals, the percept model to 6.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import scipy.io

from .cart_stimuli import exp2_stimuli
from .files import ANALYSED_EXCLUDED
from .judgments import People, load_exp1_people, load_exp2_people, write_people_csv

__all__ = ["RELEASE_REPOSITORY", "RELEASE_COMMIT", "RELEASE_SHA256", "check_release", "convert_exp1",
           "convert_exp2", "convert_people", "convert_motion_heuristic", "convert_release", "write_converted"]

RELEASE_REPOSITORY = "clbaker/BToM"

RELEASE_COMMIT = "e9ab9c14a23cf2a2e49209ca6b83053be7dc5595"

STIMULI_MAT = "BeliefDesireInference/data/stimuli.mat"
PERCEPTS_MAT = "BeliefDesireInference/code/visilibity/observation_distribution.mat"
EXP1_RESULTS_MAT = {
    "btom": "BeliefDesireInference/data/btom_results_complete.mat",
    "true_belief": "BeliefDesireInference/data/truebelief_results_complete.mat",
    "no_cost": "BeliefDesireInference/data/nocost_results_complete.mat",
}
EXP2_RESULTS_MAT = {
    "btom": "WhatisWhere/Data/BToM/discount0.999900-cost1.0/results/results.mat",
    "true_belief": "WhatisWhere/Data/TrueBelief/discount0.999900-cost1.0/results/results.mat",
    "no_cost": "WhatisWhere/Data/NoCost/discount0.999900-cost0.0/results/results.mat",
}
PEOPLE_FILES = ("BeliefDesireInference/data/human_data.mat", "WhatisWhere/Data/carts.csv",
                "WhatisWhere/Data/carts-mean.csv")
MOTION_HEURISTIC_MAT = {1: "BeliefDesireInference/data/motionheuristic_results_complete.mat",
                        2: "WhatisWhere/Data/MotionHeuristic/results.mat"}

RELEASE_SHA256 = {
    STIMULI_MAT: "17b2032f1e031fe6c5acdf8bbca7f63441218700af1ad2d860ab1271684dbedd",
    PERCEPTS_MAT: "7c4951038bdafb32775f9ab3c5ce40938fc8c0116610eb9d8dfd05122f40fac5",
    EXP1_RESULTS_MAT["btom"]: "623fc1c76e3725075e5b83ae6bee0d668ab453752df71dea166bcad353cda040",
    EXP1_RESULTS_MAT["true_belief"]: "a78714f324aae8a5328f8854f16df2caba3c3872cd220adba635ccac62e96b57",
    EXP1_RESULTS_MAT["no_cost"]: "7a538c0d36589bcde91d9dc1bcf2fb142dfee8039ee018daaf3816d91b809149",
    EXP2_RESULTS_MAT["btom"]: "9e5333803f5f549afbd52a26f302ae4a5cae340dae5d18debcb73833ecd36d0e",
    EXP2_RESULTS_MAT["true_belief"]: "c49732d9774dd57492ad30463b3c43862e0e800957d28dcf62f2634e49f9c0ef",
    EXP2_RESULTS_MAT["no_cost"]: "a846253099809ea397548449cc98c96ce4faca7fa3fa266a044848b9a1c79478",
    PEOPLE_FILES[0]: "42795b261f4bd3d4886c49efb40d6bb4b2e8bbb53f0eb3b0c09518e15af86c6c",
    PEOPLE_FILES[1]: "d9673245778f8307eb47e078e9a8a0b88189212aba77c677623e7ed625033370",
    PEOPLE_FILES[2]: "a7f3ccd7e86b1447e66eee08e229c65e4f3c15740a0941267c877e89ccb4fb02",
    MOTION_HEURISTIC_MAT[1]: "f467cd079c013728ef834b90d5da3f6f73b2b35681606df818ebdf08f9237ca2",
    MOTION_HEURISTIC_MAT[2]: "b0d9d1308ae2f4f78fb46c713c3d7fefd5288208184fcc69af2690fce55ef2a9",
}
"""SHA-256 of every release file the conversion reads (from the release's SHA256SUMS)."""

EXP2_BETAS = [0.25 * k for k in range(1, 21)]
"""Experiment 2's 20 betas, 0.25..5: the third axis of each ``results.mat`` ``results``;
the values themselves are not stored in the ``.mat`` files."""

FINISHED_INDEX = 76
"""Path index of the absorbing state entered after EAT (BeliefDesireInference/data/stimuli.mat)."""

PREDICTION_DECIMALS = 5
PERCEPT_DECIMALS = 6

EXP1_COORDS = ("1-based (x,y); path index i -> x=(i-1)%15+1, y=(i-1)//15+1; index 76 = absorbing "
               "'finished' state after EAT")
EXP1_PERCEPTS_SOURCE = (
    "Percept model of the original BToM implementation (clbaker/BToM, "
    "BeliefDesireInference/code/visilibity/observation_distribution.mat): 360-degree isovist from the "
    "centre of the agent's cell; P(seeing the hidden spot's content) = fraction of that cell's area "
    "inside the isovist.")
EXP1_PERCEPTS_LAYOUT = (
    "world_sets[w][obs][cell][world]: w = wall layout 0..2 (as in exp1_stimuli.json world_sets), obs = "
    "[empty spot seen, L seen, M seen, not seen], cell = 0..75 (MATLAB linear index 1..76 on the 15x5 "
    "grid, x fastest; 76 = finished), world = [L in hidden spot, M in hidden spot, nothing]")
EXP1_REFERENCE_SOURCE = (
    "Predictions of the original BToM implementation (Baker, Jara-Ettinger, Saxe & Tenenbaum 2017, "
    "Nature Human Behaviour 1:0064), Experiment 1, as published in the authors' public code release "
    "(clbaker/BToM, BeliefDesireInference/data/*_results_complete.mat).")
EXP1_REFERENCE_LAYOUT = (
    "models[name][quantity][beta_index][scenario_index][k]; scenario_index 0..77 is scenario id 1..78; "
    "desire k = [truck at visible spot (K), goal-2 truck (L), goal-3 truck (M)] as posterior mean "
    "utility level on the 1..7 scale; belief k = [L, M, nothing] in the hidden spot, the agent's belief "
    "at the start of the path (posterior mean).")
EXP1_ANALYSED = "all ids except 11, 12, 22, 71, 72 (flagged irrational)"
EXP2_REFERENCE_SOURCE = (
    "Predictions of the original BToM implementation, Experiment 2 ('what is where', food carts), from "
    "the authors' public code release (clbaker/BToM, WhatisWhere/Data/*/results/results.mat).")
EXP2_REFERENCE_LAYOUT = (
    "models[name][beta_index][scenario_index][k]: scenario_index 0..18 in model order "
    "(exp2_stimuli.json scenarios), k = posterior probability of the 6 rated arrangements w1..w6 "
    "(CAB, BAC, CBA, ABC, BCA, ACB: carts at the left, middle, right spot).")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def check_release(release_dir: str | os.PathLike, files: tuple[str, ...] | None = None) -> Path:
    """Verify the release files the conversion reads against :data:`RELEASE_SHA256`.

    :param release_dir: the release's root (holding ``BeliefDesireInference/`` and ``WhatisWhere/``).
    :param files: the relative paths to check (default: all of :data:`RELEASE_SHA256`).
    :returns: ``release_dir`` as a Path.
    :raises ValueError: one line: the folder is not the release (none of the files is there),
        or it names the first missing file or checksum mismatch.
    """
    root = Path(release_dir)
    names = tuple(RELEASE_SHA256) if files is None else files
    if not any((root / name).is_file() for name in names):
        raise ValueError(f"{root} is not the BToM release (clbaker/BToM at {RELEASE_COMMIT}): "
                         f"none of its data files, e.g. {names[0]}, is there")
    for name in names:
        path = root / name
        if not path.is_file():
            raise ValueError(f"release file {name} is missing from {root}")
        if _sha256(path) != RELEASE_SHA256[name]:
            raise ValueError(f"release file {name} in {root} does not match its SHA-256 "
                             f"(expected {RELEASE_SHA256[name]} as at commit {RELEASE_COMMIT})")
    return root


def _load(root: Path, name: str) -> dict:
    return scipy.io.loadmat(root / name)


def _world_entry(world: np.ndarray) -> dict:
    """One world of ``worlds`` (BeliefDesireInference/data/stimuli.mat), as the JSON has it.

    :param world: a (1, 1) MATLAB struct with ``obst_pose`` (2, 1), ``obst_sz`` (2, 1),
        ``goal_space`` (2, 2) and ``goal_pose`` a (1, 3) cell of (2, 1) positions, empty
        where that truck is absent.
    :returns: {"obst_pose": [x, y], "obst_sz": [w, h], "goal_pose_K_L_M": 3 x ([x, y] or None),
        "goal_space": [[x_min, x_max], [y_min, y_max]]}.
    """
    w = world[0, 0]
    goals = [g.ravel().tolist() if g.size else None for g in w["goal_pose"].ravel()]
    return {"obst_pose": w["obst_pose"].ravel().tolist(), "obst_sz": w["obst_sz"].ravel().tolist(),
            "goal_pose_K_L_M": goals, "goal_space": w["goal_space"].tolist()}


def _path_xy(path_index: list[int], width: int) -> list:
    """Grid positions of a path: index i -> [(i-1) % width + 1, (i-1) // width + 1], 76 -> "FINISHED"."""
    return ["FINISHED" if i == FINISHED_INDEX else [(i - 1) % width + 1, (i - 1) // width + 1]
            for i in path_index]


def _scenario_entry(number: int, scenario: np.ndarray, width: int) -> dict:
    """One element of ``scenario`` (BeliefDesireInference/data/stimuli.mat), as the JSON has it.

    ``world_set`` and ``path_id`` are ``condition(1)`` and ``condition(3)``; ``true_world`` is
    ``world_ind`` (equal to ``condition(2)``); ``path_index`` is ``path`` (1, T).

    :param number: the scenario id, 1..78 (its position in ``scenario``).
    :param scenario: a (1, 1) MATLAB struct.
    :param width: the grid width (15).
    """
    s = scenario[0, 0]
    condition = s["condition"].ravel().tolist()
    path = s["path"].ravel().tolist()
    return {"id": number, "world_set": condition[0], "true_world": int(s["world_ind"][0, 0]),
            "path_id": condition[2], "finished": bool(s["finished"][0, 0]),
            "irrational": bool(s["irrational"][0, 0]), "in_73_analysed": number not in ANALYSED_EXCLUDED,
            "path_index": path, "path_xy": _path_xy(path, width)}


def exp1_stimuli(root: Path) -> dict:
    """``exp1_stimuli.json`` from BeliefDesireInference/data/stimuli.mat.

    ``grid_size_xy`` is ``graph_sz`` (2, 1) of the first world; ``world_sets`` the (1, 3) cell
    ``worlds`` of (1, 3) cells of world structs (3 wall layouts x 3 worlds); ``scenarios`` the
    (1, 78) cell ``scenario``, in file order.
    """
    mat = _load(root, STIMULI_MAT)
    worlds = mat["worlds"]
    grid = worlds[0, 0][0, 0][0, 0]["graph_sz"].ravel().tolist()
    world_sets = [[_world_entry(w) for w in layout.ravel()] for layout in worlds.ravel()]
    scenarios = [_scenario_entry(k + 1, s, grid[0]) for k, s in enumerate(mat["scenario"].ravel())]
    return {"grid_size_xy": grid, "coords": EXP1_COORDS, "world_sets": world_sets, "scenarios": scenarios}


def exp1_percepts(root: Path) -> dict:
    """``exp1_percepts.json`` from BeliefDesireInference/code/visilibity/observation_distribution.mat.

    ``world_sets`` is the (1, 3) cell ``obs_dist`` of (4 observations, 76 cells, 3 worlds)
    arrays, stacked to (3, 4, 76, 3) and rounded to 6 decimals.
    """
    cells = _load(root, PERCEPTS_MAT)["obs_dist"].ravel()
    stacked = np.stack([np.asarray(c, dtype=float) for c in cells])
    return {"source": EXP1_PERCEPTS_SOURCE, "layout": EXP1_PERCEPTS_LAYOUT,
            "world_sets": np.round(stacked, PERCEPT_DECIMALS).tolist()}


def _exp1_quantity(array: np.ndarray) -> list:
    """A (3 k, 78 scenarios, 20 betas) ``desire_model``/``belief_model`` as (20, 78, 3) lists.

    Integer arrays (TrueBelief's beliefs, uint8) stay integers; floats are rounded to 5 decimals.
    """
    moved = np.transpose(array, (2, 1, 0))
    if np.issubdtype(moved.dtype, np.integer):
        return moved.astype(int).tolist()
    return np.round(moved, PREDICTION_DECIMALS).tolist()


def exp1_reference(root: Path) -> dict:
    """``exp1_reference_predictions.json`` from
    BeliefDesireInference/data/{btom,truebelief,nocost}_results_complete.mat.

    ``beta_values`` is ``beta_score_values`` (1, 20) of btom_results_complete.mat; each model's
    ``desire`` and ``belief`` are its ``desire_model`` and ``belief_model`` (3, 78, 20),
    reordered to [beta][scenario][k].
    :raises ValueError: if the three files disagree on the betas.
    """
    mats = {name: _load(root, path) for name, path in EXP1_RESULTS_MAT.items()}
    betas = mats["btom"]["beta_score_values"].ravel()
    for name, mat in mats.items():
        if not np.array_equal(mat["beta_score_values"].ravel(), betas):
            raise ValueError(f"{EXP1_RESULTS_MAT[name]} has other betas than {EXP1_RESULTS_MAT['btom']}")
    models = {name: {"desire": _exp1_quantity(mat["desire_model"]),
                     "belief": _exp1_quantity(mat["belief_model"])}
              for name, mat in mats.items()}
    return {"source": EXP1_REFERENCE_SOURCE, "layout": EXP1_REFERENCE_LAYOUT,
            "analysed_scenarios": EXP1_ANALYSED, "beta_values": betas.tolist(), "models": models}


def convert_exp1(release_dir: str | os.PathLike) -> dict[str, object]:
    """Experiment 1's three JSON objects, from a checked release.

    :param release_dir: the release's root.
    :returns: {"exp1_stimuli.json": ..., "exp1_percepts.json": ..., "exp1_reference_predictions.json": ...}.
    :raises ValueError: from :func:`check_release`.
    """
    root = check_release(release_dir, (STIMULI_MAT, PERCEPTS_MAT, *EXP1_RESULTS_MAT.values()))
    return {"exp1_stimuli.json": exp1_stimuli(root), "exp1_percepts.json": exp1_percepts(root),
            "exp1_reference_predictions.json": exp1_reference(root)}


def convert_exp2(release_dir: str | os.PathLike) -> dict[str, object]:
    """``exp2_reference_predictions.json`` from ``WhatisWhere/Data/*/results/results.mat``, and
    ``exp2_stimuli.json`` from :func:`.cart_stimuli.exp2_stimuli` (code, not release files).

    Each model's ``results`` is (6 arrangements, 19 scenarios in model order, 20 betas),
    reordered to [beta][scenario][arrangement] and rounded to 5 decimals; ``beta_values`` is
    :data:`EXP2_BETAS`.

    :param release_dir: the release's root.
    :returns: {"exp2_stimuli.json": ..., "exp2_reference_predictions.json": ...}.
    :raises ValueError: from :func:`check_release`, or if a ``results`` has another number of betas.
    """
    root = check_release(release_dir, tuple(EXP2_RESULTS_MAT.values()))
    models = {}
    for name, path in EXP2_RESULTS_MAT.items():
        results = _load(root, path)["results"]
        if results.shape[2] != len(EXP2_BETAS):
            raise ValueError(f"{path}: results has {results.shape[2]} betas, expected {len(EXP2_BETAS)}")
        models[name] = np.round(np.transpose(results, (2, 1, 0)), PREDICTION_DECIMALS).tolist()
    reference = {"source": EXP2_REFERENCE_SOURCE, "layout": EXP2_REFERENCE_LAYOUT,
                 "beta_values": list(EXP2_BETAS), "models": models}
    return {"exp2_stimuli.json": exp2_stimuli(), "exp2_reference_predictions.json": reference}


def convert_people(release_dir: str | os.PathLike) -> dict[str, object]:
    """People's judgments of both experiments (:func:`.data.judgments.load_exp1_people`,
    :func:`.data.judgments.load_exp2_people`), to be written in the long CSV format.

    :returns: {"exp1_people.csv": People, "exp2_people.csv": People}.
    :raises ValueError: from :func:`check_release`, or the loaders' checks of the means.
    """
    root = check_release(release_dir, PEOPLE_FILES)
    return {"exp1_people.csv": load_exp1_people(root), "exp2_people.csv": load_exp2_people(root)}


def convert_motion_heuristic(release_dir: str | os.PathLike) -> dict[str, object]:
    """The authors' motion-heuristic predictions, the reference row of the comparison with people.

    Experiment 1: ``desire_model`` and ``belief_model`` (3, 78) of
    motionheuristic_results_complete.mat as (78, 3); Experiment 2: ``results`` (6, 19) of
    WhatisWhere/Data/MotionHeuristic/results.mat as (19, 6), scenarios in model order as in
    ``exp2_reference_predictions.json``. Rounded to 5 decimals.

    :returns: {"exp1_motion_heuristic.json": ..., "exp2_motion_heuristic.json": ...}.
    """
    root = check_release(release_dir, tuple(MOTION_HEURISTIC_MAT.values()))
    exp1 = _load(root, MOTION_HEURISTIC_MAT[1])
    exp2 = _load(root, MOTION_HEURISTIC_MAT[2])["results"]
    return {
        "exp1_motion_heuristic.json": {
            "source": f"{RELEASE_REPOSITORY} {MOTION_HEURISTIC_MAT[1]}",
            "layout": "quantity[scenario_index][k], scenario_index 0..77 = id 1..78, k as in the "
                      "reference file",
            **{q: np.round(exp1[f"{q}_model"].T, PREDICTION_DECIMALS).tolist()
               for q in ("desire", "belief")}},
        "exp2_motion_heuristic.json": {
            "source": f"{RELEASE_REPOSITORY} {MOTION_HEURISTIC_MAT[2]}",
            "layout": "world[scenario_index][arrangement], scenarios in model order (exp2_stimuli.json)",
            "world": np.round(exp2.T, PREDICTION_DECIMALS).tolist()},
    }


def convert_release(release_dir: str | os.PathLike) -> dict[str, object]:
    """Everything ppl_ige reads, from the release: :func:`convert_exp1`, :func:`convert_exp2`,
    :func:`convert_people`, :func:`convert_motion_heuristic`, and ``RELEASE.json`` naming the
    repository, the commit and the SHA-256 of every release file read.

    :raises ValueError: (one line) the folder is not the release, a file is missing or its
        checksum differs.
    """
    root = check_release(release_dir)
    objects = {**convert_exp1(root), **convert_exp2(root), **convert_people(root),
               **convert_motion_heuristic(root)}
    objects["RELEASE.json"] = {"repository": RELEASE_REPOSITORY, "commit": RELEASE_COMMIT,
                               "files": dict(RELEASE_SHA256)}
    return objects


def write_converted(objects: dict[str, object], dest_dir: str | os.PathLike) -> Path:
    """Write each object as file ``dest_dir/<name>``, all or nothing: a :class:`.data.judgments.People`
    in the long CSV format, anything else as JSON.

    The files go into a temporary directory beside ``dest_dir``, which then replaces
    ``dest_dir`` (an existing ``dest_dir`` is moved aside first and removed after). On any
    failure the temporary directory is removed and ``dest_dir`` is left as it was.

    :param objects: {file name: JSON-serialisable object}, e.g. from :func:`convert_exp1`.
    :param dest_dir: the directory to create or replace.
    :returns: ``dest_dir`` as a Path.
    """
    dest = Path(dest_dir)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        for name, obj in objects.items():
            if isinstance(obj, People):
                write_people_csv(obj, tmp / name)
                continue
            with open(tmp / name, "w") as fh:
                json.dump(obj, fh)
        _swap_in(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def _swap_in(tmp: Path, dest: Path) -> None:
    """Rename ``tmp`` to ``dest``, moving an existing ``dest`` aside and removing it after."""
    if not dest.exists():
        os.replace(tmp, dest)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.old.", dir=dest.parent))
    os.replace(dest, old / dest.name)
    try:
        os.replace(tmp, dest)
    except BaseException:
        os.replace(old / dest.name, dest)
        raise
    finally:
        shutil.rmtree(old, ignore_errors=True)
