"""The JSON Schemas of the BToM data files (:mod:`~ppl_ige.models.btom.data`), checked whole by the validation
layer (:func:`ppl_ige.validation.read_json_file`) before any model reads them.

Each schema describes what the code relies on: every key it indexes, the types, the nesting,
the lengths it assumes (3 worlds a wall layout, 3 desire / belief values a scenario, 6 rated
arrangements, 24 worlds a prior, ...) and the ranges (1-based grid coordinates, probabilities in
0..1, desire levels in 1..7). What a schema cannot say, because it spans fields (a scenario's
layout must exist, its cells must lie on the grid, every table of predictions has one row per
beta, a list of probabilities sums to 1), :func:`check_cross_references` checks, naming the file
and the field.

Speed: the percepts and the reference predictions are big uniform arrays of numbers (28,080 in
``exp1_reference_predictions.json``); ``jsonschema`` checking every number took 0.4-0.5 s for
that file alone, on this project's 2-core test machine. Their schemas in
:data:`DATA_FILE_SCHEMAS` are therefore lean: they describe each array's outermost list (type and
length; ``_number_rows``), and :func:`check_cross_references` checks the whole array with numpy
(:func:`_check_number_array`: the exact shape, every item a JSON number, the range, then sums),
naming the first bad item's field as ``jsonschema`` would (0.05 s for that file, all five files
about 0.2 s, parsing included). :data:`FULL_DATA_FILE_SCHEMAS` has the per-number schemas; the
tests check that both refuse the same corruptions at the same field.
"""

from __future__ import annotations

import numpy as np

from ppl_ige.validation.errors import InputFileError
from ppl_ige.validation.json_files import field_name
from ppl_ige.validation.schema_parts import (
    array,
    boolean,
    integer,
    nullable,
    number,
    obj,
    one_of_values,
    text,
    vector,
)

__all__ = ["DATA_FILE_SCHEMAS", "FULL_DATA_FILE_SCHEMAS", "check_cross_references", "MAX_GRID_SIDE",
           "MAX_PATH_STEPS", "MAX_SCENARIOS", "MODEL_NAMES"]

MAX_GRID_SIDE = 100
"""The longest side of a food-truck grid (the task's is 15x5; plans grow with the cells)."""
MAX_PATH_STEPS = 1000
"""The most steps of one stimulus path (the longest of the task is 33)."""
MAX_SCENARIOS = 1000
"""The most scenarios of a stimuli file (Experiment 1 has 78, Experiment 2 19)."""
MAX_BETAS = 1000
"""The most betas of a reference file (each has 20)."""
MODEL_NAMES = ("btom", "true_belief", "no_cost")
"""The models of the reference files (the full model and the two lesions)."""

_PROBABILITY_TOLERANCE = 1e-3
"""How far a list of probabilities may sum from 1 (the files round to 5 or 6 decimals)."""

_doc = text(20_000, "a note")
_any = {"description": "any JSON value (a note)"}
_probability = number(0, 1, what="a probability")
_level = number(1, 7, what="a mean desire level")

# --------------------------------------------------------------------------------------------
# exp1_stimuli.json
# --------------------------------------------------------------------------------------------

_side = integer(1, MAX_GRID_SIDE, "a grid coordinate")
_cell = vector(2, _side, "a cell [x, y] (whole numbers, 1-based)")

_EXP1_WORLD = obj(
    {
        "obst_pose": vector(2, _side, "the wall's first cell [x, y] (whole numbers, 1-based)"),
        "obst_sz": vector(2, integer(0, MAX_GRID_SIDE, "a size in cells"),
                          "the wall's size [width, height] in cells"),
        "goal_pose_K_L_M": vector(3, nullable(_cell),
                                  "the cells of trucks K, L, M (null: not in this world)"),
        "goal_space": vector(2, vector(2, _side, "[first, last] (whole numbers, 1-based)"),
                             "[[x first, x last], [y first, y last]]"),
    },
    required=("obst_pose", "obst_sz", "goal_pose_K_L_M", "goal_space"),
    what="a world {obst_pose, obst_sz, goal_pose_K_L_M, goal_space}",
)
"""One world of a wall layout: the wall (``obst_pose``, ``obst_sz``, read by
:meth:`.trucks_world.TruckWorlds.from_stimuli`) and where the trucks stand."""

_STEP_WHAT = 'a cell [x, y] or "FINISHED"'
_EXP1_STEP = {"anyOf": [_cell, {"type": "string", "enum": ["FINISHED"], "description": _STEP_WHAT}],
              "description": _STEP_WHAT}

_EXP1_SCENARIO = obj(
    {
        "id": integer(1, 10**6, "a scenario id"),
        "world_set": integer(1, 100, "a wall layout (1-based index into world_sets)"),
        "true_world": integer(1, 3, "a world (1 L, 2 M, 3 nothing in the hidden spot)"),
        "path_id": integer(1, 10**6, "a path id"),
        "finished": boolean(),
        "irrational": boolean(),
        "in_73_analysed": boolean(),
        "path_index": array(integer(1, MAX_GRID_SIDE ** 2 + 1, "a cell index"), 1, MAX_PATH_STEPS,
                            f"a list of 1..{MAX_PATH_STEPS} cell indices"),
        "path_xy": array(_EXP1_STEP, 1, MAX_PATH_STEPS,
                         f'a path: a list of 1..{MAX_PATH_STEPS} cells [x, y] or "FINISHED"'),
    },
    required=("id", "world_set", "true_world", "path_id", "finished", "irrational", "in_73_analysed",
              "path_index", "path_xy"),
    what="a scenario {id, world_set, true_world, path_id, finished, irrational, in_73_analysed, path_index, "
         "path_xy}",
)
"""One watched path (:func:`.trucks_world.stimulus_scenario` reads ``id``, ``world_set``,
``true_world`` and ``path_xy``)."""

EXP1_STIMULI_SCHEMA = obj(
    {
        "grid_size_xy": vector(2, _side, "the grid's size [width, height] in cells"),
        "coords": _doc,
        "world_sets": array(vector(3, _EXP1_WORLD, "a wall layout: a list of 3 worlds (L, M, nothing)"),
                            1, 100, "a list of 1..100 wall layouts"),
        "scenarios": array(_EXP1_SCENARIO, 1, MAX_SCENARIOS, f"a list of 1..{MAX_SCENARIOS} scenarios"),
    },
    required=("grid_size_xy", "world_sets", "scenarios"),
    what="Experiment 1's stimuli {grid_size_xy, coords, world_sets, scenarios}",
)
"""``exp1_stimuli.json``: the grid, the wall layouts (3 worlds each) and the scenarios."""


# --------------------------------------------------------------------------------------------
# The big arrays: percepts and reference predictions
# --------------------------------------------------------------------------------------------


def _number_rows(dims: tuple, item: dict, what: str, full: bool) -> dict:
    """A nested list of ``dims`` (an int: exactly that many; None: at least one) ending in
    ``item``. Lean (``full`` False): only the outermost list is described, what is inside it is
    checked whole by numpy (:func:`_check_number_array`), with the same messages."""
    if not dims:
        return item
    n, rest = dims[0], dims[1:]
    if n is None:
        s = {"type": "array", "minItems": 1, "description": f"a non-empty list of {what}"}
    else:
        s = {"type": "array", "minItems": n, "maxItems": n, "description": f"a list of {n} {what}"}
    if full:
        s["items"] = _number_rows(rest, item, what, full)
    return s


def _percepts(full: bool) -> dict:
    return obj(
        {
            "source": _doc,
            "layout": _doc,
            "world_sets": _number_rows((None, 4, None, 3), _probability, "probabilities", full)
            | {"description": "a list of wall layouts, each [4 observations][cells][3 worlds] probabilities"},
        },
        required=("world_sets",),
        what="Experiment 1's percept model {source, layout, world_sets}",
    )


def _exp1_reference(full: bool) -> dict:
    def quantity(item, what):
        return _number_rows((None, None, 3), item, what, full) | {
            "description": f"a list [beta][scenario] of 3 {what}"}

    model = obj({"desire": quantity(_level, "mean desire levels 1..7"),
                 "belief": quantity(_probability, "probabilities")},
                required=("desire", "belief"), what="a model's predictions {desire, belief}")
    return obj(
        {
            "source": _doc,
            "layout": _doc,
            "analysed_scenarios": _doc,
            "beta_values": array(number(above=0, maximum=1000, what="a beta"), 1, MAX_BETAS,
                                 f"a list of 1..{MAX_BETAS} betas"),
            "models": obj({name: model for name in MODEL_NAMES}, required=MODEL_NAMES,
                          what=f"the models {list(MODEL_NAMES)}"),
        },
        required=("beta_values", "models"),
        what="Experiment 1's reference predictions {source, layout, analysed_scenarios, beta_values, models}",
    )


def _exp2_reference(full: bool) -> dict:
    table = _number_rows((None, None, 6), _probability, "probabilities (w1..w6)", full) | {
        "description": "a list [beta][scenario] of 6 probabilities (w1..w6)"}
    return obj(
        {
            "source": _doc,
            "layout": _doc,
            "beta_values": array(number(above=0, maximum=1000, what="a beta"), 1, MAX_BETAS,
                                 f"a list of 1..{MAX_BETAS} betas"),
            "models": obj({name: table for name in MODEL_NAMES}, required=MODEL_NAMES,
                          what=f"the models {list(MODEL_NAMES)}"),
        },
        required=("beta_values", "models"),
        what="Experiment 2's reference predictions {source, layout, beta_values, models}",
    )


def _motion_heuristic(quantities: dict, full: bool) -> dict:
    return obj(
        {"source": _doc, "layout": _doc,
         **{q: _number_rows((None, n), item, what, full) | {"description": f"a list [scenario] of {n} {what}"}
            for q, (n, item, what) in quantities.items()}},
        required=tuple(quantities),
        what="the motion heuristic's predictions {source, layout, " + ", ".join(quantities) + "}",
    )


# --------------------------------------------------------------------------------------------
# exp2_stimuli.json
# --------------------------------------------------------------------------------------------

_CARTS = ("A", "B", "C")
_SPOTS = ("13", "16", "18")
_cart = one_of_values(_CARTS, "a cart A, B or C")
_idx = integer(1, 18, "a cell index 1..18")
_state = integer(1, 21, "a state 1..21")
_xy6 = {"x": integer(1, 6, "an x"), "y": integer(1, 3, "a y")}
_cell6 = obj({"idx": _idx, **_xy6}, required=("idx", "x", "y"), what="a cell {idx, x, y}")
_world_index = integer(1, 24, "a world 1..24")
_dist24 = vector(24, _probability, "a list of 24 probabilities (one a world)")
_bool_of_cart = obj({c: boolean() for c in _CARTS}, required=_CARTS, what="{A, B, C: true or false}")
_cart_at_spot = obj({s: _cart for s in _SPOTS}, required=_SPOTS, what='{"13", "16", "18": a cart}')

_EXP2_GRID = obj(
    {
        "width": integer(6, 6, "the grid's width"),
        "height": integer(3, 3, "the grid's height"),
        "free_cells": array(_cell6, 1, 18, "a list of 1..18 cells {idx, x, y}"),
        "wall_cells": array(_cell6, 0, 18, "a list of cells {idx, x, y}"),
        "obstacle_rects": array({"type": "object", "description": "a rectangle {x, y, w, h}"}, 0, 18,
                                "a list of rectangles"),
        "layout_rows": array(text(200), 0, 3, "a list of rows (text)"),
        "extra_states": {"type": "object", "description": "an object (notes on states 19-21)"},
        "moves": _doc,
    },
    required=("width", "height", "free_cells"),
    what="the grid {width, height, free_cells, wall_cells, ...}",
)

_EXP2_WORLD = obj(
    {
        "w": _world_index,
        "code": text(100),
        "arrangement": text(3, "an arrangement such as CAB"),
        "cart_at_spot": _cart_at_spot,
        "spot_of_cart": obj({c: one_of_values([int(s) for s in _SPOTS], "a spot 13, 16 or 18")
                             for c in _CARTS}, required=_CARTS, what="{A, B, C: a spot}"),
        "open": _bool_of_cart,
        "goal_pose_index": integer(1, 6, "an arrangement index"),
        "goal_open_index": integer(1, 4, "an open/closed index"),
        "rated_arrangement": text(10, "a rated arrangement id"),
    },
    required=("cart_at_spot", "open"),
    what="a world {w, code, arrangement, cart_at_spot, spot_of_cart, open, ...}",
)
"""One of the 24 worlds: which cart stands at which spot and which carts are open (read by
:func:`.carts_world._build_scene`)."""

_EXP2_SCENARIO = obj(
    {
        "id": integer(1, 10**6, "a scenario id"),
        "model_label": text(200),
        "kind": one_of_values(("train", "complete", "incomplete"),
                              'one of "train", "complete", "incomplete"'),
        "csv_row": integer(1, MAX_SCENARIOS, "a row"),
        "actions": array(integer(1, 6, "an action 1..6"), 1, MAX_PATH_STEPS, "a list of actions 1..6"),
        "action_labels": array(one_of_values(("Le", "Ri", "Up", "Do", "Ca", "St")), 1, MAX_PATH_STEPS,
                               "a list of action labels"),
        "path_states": array(_state, 2, MAX_PATH_STEPS + 1, "a list of at least 2 states 1..21"),
        "path_cells": array(_cell6, 0, MAX_PATH_STEPS, "a list of cells {idx, x, y}"),
        "n_moves_after_entry": integer(0, MAX_PATH_STEPS, "a number of moves"),
        "final_action": integer(1, 6, "an action 1..6"),
        "final_action_label": text(2),
        "destination_spot": nullable(integer(1, 18, "a spot")),
        "observer_world_prior": _doc,
        "true_world": nullable(_world_index),
    },
    required=("id", "model_label", "kind", "actions", "action_labels", "path_states"),
    what="a scenario {id, model_label, kind, actions, action_labels, path_states, ...}",
)
"""One watched path (:func:`.carts_world._build_scene` reads ``id``, ``model_label``, ``kind``,
``actions``, ``action_labels`` and ``path_states``)."""


def _priors(entry: dict, required, what: str) -> dict:
    notes = {"definition": _doc, "observer_prior_over_agent_priors": _doc, "observer_prior_over_worlds": _doc}
    priors = array(obj(entry, required=required, what=what), 1, 1000, f"a non-empty list of {what}")
    return obj({**notes, "priors": priors}, required=("priors",), what="{definition, priors}")


_rows = array(integer(1, MAX_SCENARIOS, "a row"), 0, MAX_SCENARIOS, "a list of rows")
_prior_entry = {"id": integer(1, 1000, "a prior id"), "code": text(100), "description": _doc,
                "boosted_worlds": array(_world_index, 0, 24, "a list of worlds 1..24"), "dist": _dist24}

EXP2_STIMULI_SCHEMA = obj(
    {
        "source": _any,
        "conventions": _any,
        "grid": _EXP2_GRID,
        "cart_spots": vector(3, obj({"spot": integer(1, 3, "a spot number"), "code": text(10), "idx": _idx,
                                     **_xy6, "stimulus_position": _doc},
                                    required=("idx",), what="a cart spot {spot, code, idx, x, y, ...}"),
                             "a list of 3 cart spots"),
        "entry": obj({"limbo_state": _state, "enter_action": integer(1, 6, "an action 1..6"),
                      "enter_action_label": text(2), "first_cell": _cell6, "note": _doc},
                     required=("first_cell",), what="the entry {limbo_state, enter_action, first_cell, ...}"),
        "worlds": vector(24, _EXP2_WORLD, "a list of 24 worlds"),
        "rated_arrangements": vector(6, obj({"id": text(10, "an arrangement id"),
                                             "arrangement": text(3, "an arrangement such as CAB"),
                                             "code": text(100), "cart_at_spot": _cart_at_spot,
                                             "worlds": array(_world_index, 1, 24, "a list of worlds 1..24")},
                                            required=("id", "arrangement", "worlds"),
                                            what="a rated arrangement {id, arrangement, worlds, ...}"),
                                     "a list of 6 rated arrangements"),
        "rated_arrangements_note": _doc,
        "visibility": obj({"rule": _doc,
                           "per_cell": array(obj({"idx": _idx, **_xy6, "visible_spot": nullable(_idx)},
                                                 required=("idx", "visible_spot"),
                                                 what="{idx, x, y, visible_spot}"), 0, 18,
                                             "a list of cells {idx, visible_spot}"),
                           "observations": _any, "obs_timing": _doc},
                          required=("per_cell",), what="the visibility {rule, per_cell, ...}"),
        "scenarios": array(_EXP2_SCENARIO, 1, MAX_SCENARIOS, f"a list of 1..{MAX_SCENARIOS} scenarios"),
        "presentation_order": obj(
            {"RealOrder": array(integer(1, MAX_SCENARIOS, "a row"), 1, MAX_SCENARIOS, "a list of rows"),
             "csv_row_of_model_scenario": array(integer(1, MAX_SCENARIOS, "a row"), 1, MAX_SCENARIOS,
                                                "a list of rows (one a scenario)"),
             "model_scenario_of_csv_row": array(integer(1, MAX_SCENARIOS, "a scenario"), 1, MAX_SCENARIOS,
                                                "a list of scenarios"),
             "meaning": _doc,
             "csv_rows_complete": _rows,
             "csv_rows_incomplete": _rows},
            required=("csv_row_of_model_scenario",),
            what="the presentation order {csv_row_of_model_scenario, ...}"),
        "agent_priors": _priors(_prior_entry, ("dist",), "priors {id, dist, ...}"),
        "agent_priors_train": _priors(_prior_entry, ("dist",), "priors {id, dist, ...}"),
        "true_belief_model_priors": _priors(
            {"id": integer(1, 1000, "a prior id"), "arrangement": text(3, "an arrangement such as CAB"),
             "worlds": array(_world_index, 1, 24, "a list of worlds 1..24"),
             "dist_test": _dist24, "dist_train": _dist24},
            ("arrangement", "dist_test", "dist_train"), "priors {arrangement, dist_test, dist_train, ...}"),
        "rewards": obj({**{c: number(-1e6, 1e6, what="a reward") for c in _CARTS}, "when": _doc},
                       required=_CARTS, what="the rewards {A, B, C}"),
        "action_cost": obj({**{m: number(0, 1e6, what="a cost") for m in ("BToM", "TrueBelief", "NoCost")},
                            "when": _doc},
                           required=("BToM",), what="the action costs {BToM, TrueBelief, NoCost}"),
        "discount": number(above=0, maximum=1, what="a discount"),
        "actions": vector(6, obj({"a": integer(1, 6, "an action 1..6"), "label": text(2),
                                  "dxdy": vector(2, integer(-1, 1, "a step"),
                                                 "a move [dx, dy] (-1, 0 or 1 each)"),
                                  "meaning": _doc},
                                 required=("dxdy",), what="an action {a, label, dxdy, meaning}"),
                          "a list of 6 actions (Le, Ri, Up, Do, Ca, St)"),
        "other_parameters": _any,
        "checks": _any,
    },
    required=("grid", "cart_spots", "entry", "worlds", "rated_arrangements", "visibility", "scenarios",
              "presentation_order", "agent_priors", "agent_priors_train", "true_belief_model_priors",
              "rewards", "action_cost", "discount", "actions"),
    what="Experiment 2's stimuli {grid, cart_spots, entry, worlds, rated_arrangements, visibility, "
         "scenarios, ...}",
)
"""``exp2_stimuli.json``: the 6x3 grid, the 3 cart spots, the 24 worlds, the 6 rated
arrangements, what each cell sees, the scenarios, the agent's candidate priors, the rewards, the
cost, the discount and the 6 actions (everything :func:`.carts_world._build_scene` and
:func:`.against_people.exp2_in_release_order` read)."""


def _schemas(full: bool) -> dict:
    return {
        "exp1_stimuli.json": EXP1_STIMULI_SCHEMA,
        "exp1_percepts.json": _percepts(full),
        "exp1_reference_predictions.json": _exp1_reference(full),
        "exp2_stimuli.json": EXP2_STIMULI_SCHEMA,
        "exp2_reference_predictions.json": _exp2_reference(full),
        "exp1_motion_heuristic.json": _motion_heuristic(
            {"desire": (3, _level, "mean desire levels 1..7"), "belief": (3, _probability, "probabilities")},
            full),
        "exp2_motion_heuristic.json": _motion_heuristic(
            {"world": (6, _probability, "probabilities (w1..w6)")}, full),
    }


DATA_FILE_SCHEMAS: dict[str, dict] = _schemas(full=False)
"""File name -> the schema :func:`.data.read_json` checks it against (with
:func:`check_cross_references`, which checks the big arrays' numbers)."""
FULL_DATA_FILE_SCHEMAS: dict[str, dict] = _schemas(full=True)
"""File name -> the schema with every number of the big arrays checked by ``jsonschema``
(slower; the same files pass and fail as with :data:`DATA_FILE_SCHEMAS` and
:func:`check_cross_references`)."""


# --------------------------------------------------------------------------------------------
# What JSON Schema cannot say
# --------------------------------------------------------------------------------------------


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
