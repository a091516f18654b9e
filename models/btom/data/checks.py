"""What the JSON Schemas of the BToM data files (:mod:`.schemas`) cannot say, checked with numpy
after the schema passed: fields that span others (a scenario's layout must exist, its cells lie
on the grid, every table of predictions has one row per beta, a list of probabilities sums to 1)
and the big uniform arrays of numbers whose schemas are lean (:func:`_check_number_array`: the
exact shape, every item a JSON number, the range, then the sums), each refusal one line naming
the file and the field as ``jsonschema`` would. :func:`check_cross_references` is the entry.
"""

from __future__ import annotations

import numpy as np

from ppl_ige.validation.errors import InputFileError
from ppl_ige.validation.json_files import field_name

from .schemas import (  # noqa: F401 - the old module (data_schemas) held both halves
    _PROBABILITY_TOLERANCE,
    DATA_FILE_SCHEMAS,
    FULL_DATA_FILE_SCHEMAS,
    MAX_BETAS,
    MAX_GRID_SIDE,
    MAX_PATH_STEPS,
    MAX_SCENARIOS,
    MODEL_NAMES,
)

__all__ = ["check_cross_references"]


class _Refusal(Exception):
    def __init__(self, path, message):
        super().__init__(message)
        self.path, self.message = tuple(path), message


def _refuse(path, message: str):
    raise _Refusal(path, message)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_number_array(value, path, shape: tuple, lo: float, hi: float, what: str, why: tuple = ()
                        ) -> np.ndarray:
    """``value`` as a float array of ``shape`` (None: any length), every item a number in
    ``[lo, hi]``; else the first bad item's field (a list that is not one, of the wrong length or
    empty, an item that is not a number or out of range), depth first, in file order.

    :param why: per dimension, the reason for its length, for the message ("one a beta").
    """
    why = tuple(why) + ("",) * (len(shape) - len(why))
    try:
        a = np.array(value, dtype=float)
        ok = a.ndim == len(shape) and all(n is None or a.shape[k] == n for k, n in enumerate(shape))
    except (TypeError, ValueError):  # a ragged list, or an item that is not a number
        ok = False
    if ok and {type(v) for v in _innermost(value)} <= {int, float}:  # numpy reads "0.5" and true as numbers
        bad = ~((a >= lo) & (a <= hi))
        if bad.any():
            where = tuple(int(i) for i in np.argwhere(bad)[0])
            _refuse(path + where, f"expected {what} {lo:g}..{hi:g}, got {_item(value, where)!r}")
        return a
    # find the first problem, depth first, for the message
    def walk(v, p, dims):
        if not dims:
            if not _is_number(v):
                _refuse(p, f"expected {what} {lo:g}..{hi:g}, got {_got(v)}")
            return
        n, reason = dims[0], why[len(shape) - len(dims)]
        reason = f" ({reason})" if reason else ""
        if not isinstance(v, list):
            _refuse(p, f"expected a list{'' if n is None else f' of {n} items'}{reason}, got {_got(v)}")
        if n is not None and len(v) != n:
            _refuse(p, f"expected a list of {n} items{reason}, got a list of {len(v)}")
        if not v:
            _refuse(p, "expected a non-empty list, got a list of 0")
        for k, item in enumerate(v):
            walk(item, p + (k,), dims[1:])

    walk(value, tuple(path), shape)
    # the same lengths everywhere but a dimension of free length differs: name where it differs
    first = value
    ref = []
    for _ in shape:
        ref.append(len(first))
        first = first[0]

    def lengths(v, p, k):
        if k == len(shape):
            return
        if len(v) != ref[k]:
            _refuse(p, f"expected a list of {ref[k]} items (as the first), got a list of {len(v)}")
        for j, item in enumerate(v):
            lengths(item, p + (j,), k + 1)

    lengths(value, tuple(path), 0)
    _refuse(path, f"expected a regular array of {what}")  # not reached


def _got(v) -> str:
    """How a message shows the value found (as the validation layer does)."""
    if isinstance(v, dict):
        return "an object"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _innermost(value):
    while isinstance(value, list) and value and isinstance(value[0], list):
        value = [x for row in value for x in row]
    return value


def _item(value, where):
    for k in where:
        value = value[k]
    return value


def _check_sums(a: np.ndarray, axis: int, path, what: str) -> None:
    """Every list along ``axis`` (1 or -1) of ``a`` sums to 1 (within the files' rounding)."""
    sums = a.sum(axis=axis)
    bad = np.abs(sums - 1) > _PROBABILITY_TOLERANCE
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        if axis == -1:
            _refuse(tuple(path) + where, f"expected {what} summing to 1, got a sum of {sums[where]:.6g}")
        _refuse(tuple(path) + where[:axis], f"expected {what} summing to 1, got a sum of {sums[where]:.6g} "
                                            f"at {list(where[axis:])}")


def _exp1_stimuli(d: dict) -> None:
    nx, ny = d["grid_size_xy"]
    layouts = d["world_sets"]

    def on_grid(xy, p):
        if not (xy[0] <= nx and xy[1] <= ny):
            _refuse(p, f"expected a cell of the {nx}x{ny} grid, got {xy}")

    for i, layout in enumerate(layouts):
        first = layout[0]
        for j, w in enumerate(layout):
            p = ("world_sets", i, j)
            (x0, y0), (sx, sy) = w["obst_pose"], w["obst_sz"]
            if x0 + sx - 1 > nx or y0 + sy - 1 > ny:
                _refuse(p + ("obst_sz",), f"expected a wall inside the {nx}x{ny} grid, got one from "
                                         f"{[x0, y0]} of size {[sx, sy]}")
            if w["obst_pose"] != first["obst_pose"] or w["obst_sz"] != first["obst_sz"]:
                _refuse(p, "expected the walls of the layout's first world (the worlds of a layout share "
                           "its walls)")
            for k, g in enumerate(w["goal_pose_K_L_M"]):
                if g is not None:
                    on_grid(g, p + ("goal_pose_K_L_M", k))
    seen = {}
    for i, s in enumerate(d["scenarios"]):
        p = ("scenarios", i)
        if s["id"] in seen:
            _refuse(p + ("id",), f"expected a new scenario id, got {s['id']} again "
                                 f"(scenarios[{seen[s['id']]}])")
        seen[s["id"]] = i
        if s["world_set"] > len(layouts):
            _refuse(p + ("world_set",), f"expected a wall layout 1..{len(layouts)} (world_sets has "
                                        f"{len(layouts)}), got {s['world_set']}")
        for k, step in enumerate(s["path_xy"]):
            if not isinstance(step, str):
                on_grid(step, p + ("path_xy", k))
        for k, c in enumerate(s["path_index"]):
            if c > nx * ny + 1:
                _refuse(p + ("path_index", k), f"expected a cell index 1..{nx * ny + 1}, got {c}")
        if len(s["path_index"]) != len(s["path_xy"]):
            _refuse(p + ("path_index",), f"expected {len(s['path_xy'])} cell indices (as path_xy), "
                                         f"got {len(s['path_index'])}")


def _exp1_percepts(d: dict) -> None:
    p = ("world_sets",)
    a = _check_number_array(d["world_sets"], p, (None, 4, None, 3), 0, 1, "a probability")
    _check_sums(a, 1, p, "the 4 observations' probabilities of each [cell, world]")


def _beta_tables(models: dict, betas: list, quantities, p0: tuple) -> None:
    """Every (quantity) table has one row per beta and the same scenarios as the first."""
    first = None
    for name in MODEL_NAMES:
        for q, (k, lo, hi, what, sums) in quantities.items():
            value = models[name] if q is None else models[name][q]
            p = p0 + ((name,) if q is None else (name, q))
            a = _check_number_array(value, p, (len(betas), first, k), lo, hi, what,
                                    ("one a beta of beta_values",))
            first = a.shape[1]
            if sums:
                _check_sums(a, -1, p, f"{k} probabilities")


def _exp1_reference(d: dict) -> None:
    betas = d["beta_values"]
    if len(set(betas)) != len(betas):
        _refuse(("beta_values",), "expected different betas, got one twice")
    _beta_tables(d["models"], betas, {"desire": (3, 1, 7, "a mean desire level", False),
                                      "belief": (3, 0, 1, "a probability", True)}, ("models",))


def _exp2_reference(d: dict) -> None:
    betas = d["beta_values"]
    if len(set(betas)) != len(betas):
        _refuse(("beta_values",), "expected different betas, got one twice")
    _beta_tables(d["models"], betas, {None: (6, 0, 1, "a probability", True)}, ("models",))


def _exp2_stimuli(d: dict) -> None:
    free = {c["idx"] for c in d["grid"]["free_cells"]}
    states = free | {19, 20, 21}
    for i, c in enumerate(d["grid"]["free_cells"]):
        if c["idx"] != c["x"] + 6 * (c["y"] - 1):
            _refuse(("grid", "free_cells", i), f"expected idx = x + 6 (y - 1), got {c}")
    for i, c in enumerate(d["cart_spots"]):
        if c["idx"] not in free:
            _refuse(("cart_spots", i, "idx"), f"expected a free cell {sorted(free)}, got {c['idx']}")
    if d["entry"]["first_cell"]["idx"] not in free:
        _refuse(("entry", "first_cell", "idx"), f"expected a free cell {sorted(free)}, got "
                                                f"{d['entry']['first_cell']['idx']}")
    spots = {str(c["idx"]) for c in d["cart_spots"]}
    for i, c in enumerate(d["visibility"]["per_cell"]):
        if c["visible_spot"] is not None and str(c["visible_spot"]) not in spots:
            _refuse(("visibility", "per_cell", i, "visible_spot"),
                    f"expected a cart spot {sorted(spots)} or null, got {c['visible_spot']}")
    for i, w in enumerate(d["worlds"]):
        if not spots <= set(w["cart_at_spot"]):
            _refuse(("worlds", i, "cart_at_spot"), f"expected the cart spots {sorted(spots)}")
    covered = []
    for r in d["rated_arrangements"]:
        covered += r["worlds"]
    if sorted(covered) != list(range(1, 25)):
        _refuse(("rated_arrangements",),
                "expected every world 1..24 in exactly one rated arrangement's worlds")
    arrangements = {r["arrangement"] for r in d["true_belief_model_priors"]["priors"]}
    for j, r in enumerate(d["rated_arrangements"]):
        if r["arrangement"] not in arrangements:
            _refuse(("rated_arrangements", j, "arrangement"),
                    f"expected an arrangement of true_belief_model_priors, got {r['arrangement']!r}")
    for group in ("agent_priors", "agent_priors_train", "true_belief_model_priors"):
        for i, prior in enumerate(d[group]["priors"]):
            for key in ("dist",) if group != "true_belief_model_priors" else ("dist_test", "dist_train"):
                total = sum(prior[key])
                if abs(total - 1) > _PROBABILITY_TOLERANCE:
                    _refuse((group, "priors", i, key),
                            f"expected probabilities summing to 1, got a sum of {total:.6g}")
    n = len(d["scenarios"])
    ids = set()
    for i, s in enumerate(d["scenarios"]):
        p = ("scenarios", i)
        if s["id"] in ids:
            _refuse(p + ("id",), f"expected a new scenario id, got {s['id']} again")
        ids.add(s["id"])
        if len(s["actions"]) != len(s["path_states"]) - 1 or len(s["action_labels"]) != len(s["actions"]):
            _refuse(p + ("actions",), f"expected {len(s['path_states']) - 1} actions and labels (one a step "
                                      f"of path_states), got {len(s['actions'])} and "
                                      f"{len(s['action_labels'])}")
        for k, sid in enumerate(s["path_states"][:-1]):
            if sid not in states:
                _refuse(p + ("path_states", k), f"expected a free cell or 19..21, got {sid}")
    rows = d["presentation_order"]["csv_row_of_model_scenario"]
    if sorted(rows) != list(range(1, n + 1)):
        _refuse(("presentation_order", "csv_row_of_model_scenario"),
                f"expected the rows 1..{n} in some order (one a scenario), got {rows}"[:300])


def _motion_heuristic_check(quantities):
    def check(d):
        first = None
        for q, (k, lo, hi, what, sums) in quantities.items():
            a = _check_number_array(d[q], (q,), (first, k), lo, hi, what)
            first = a.shape[0]
            if sums:
                _check_sums(a, -1, (q,), f"{k} probabilities")
    return check


_CHECKS = {
    "exp1_stimuli.json": _exp1_stimuli,
    "exp1_percepts.json": _exp1_percepts,
    "exp1_reference_predictions.json": _exp1_reference,
    "exp2_stimuli.json": _exp2_stimuli,
    "exp2_reference_predictions.json": _exp2_reference,
    # the heuristic's scores are in range but not normalised (its beliefs sum to 1 within 0.03 only)
    "exp1_motion_heuristic.json": _motion_heuristic_check({"desire": (3, 1, 7, "a mean desire level", False),
                                                     "belief": (3, 0, 1, "a probability", False)}),
    "exp2_motion_heuristic.json": _motion_heuristic_check({"world": (6, 0, 1, "a probability", False)}),
}


def check_cross_references(name: str, document, where: str | None = None) -> None:
    """Check what the schema of the data file ``name`` cannot say, in a ``document`` that passed
    the schema (:data:`DATA_FILE_SCHEMAS` ``[name]``).

    - ``exp1_stimuli.json``: every scenario's ``world_set`` names a layout of ``world_sets``, its
      cells lie on the grid (``grid_size_xy``), ``path_index`` has a cell index a step of
      ``path_xy``, ids are unique; walls lie inside the grid and the worlds of a layout share them;
    - ``exp1_percepts.json``: ``world_sets`` is a (layouts, 4, cells, 3) array of probabilities
      whose 4 observations sum to 1;
    - the reference predictions: each model's table has one row per beta (``beta_values``, all
      different) and the same scenarios as the first, its numbers in range (desire levels 1..7,
      probabilities 0..1 summing to 1); the motion heuristics: (scenarios, 3 or 6) arrays in
      range (the heuristic's scores are not normalised);
    - ``exp2_stimuli.json``: cell indices agree with x, y; the cart spots, the entry and the
      scenarios' states are free cells; every world 1..24 is in one rated arrangement; each
      rated arrangement has TrueBelief priors; the priors sum to 1; a scenario has one action a
      step; ``csv_row_of_model_scenario`` is a permutation of the scenarios.

    :param where: how the message names the file (default: ``data file NAME``).
    :raises InputFileError: one line naming the file, the field and what was expected.
    """
    check = _CHECKS.get(name)
    if check is None:
        return
    try:
        check(document)
    except _Refusal as e:
        raise InputFileError(f"{where or 'data file ' + name}: {field_name(e.path)}: {e.message}") from None
