"""The JSON Schemas of the BToM data files (:mod:`~ppl_ige.models.btom.data`), checked whole by the validation
layer (:func:`ppl_ige.validation.read_json_file`) before any model reads them.

Each schema describes what the code relies on: every key it indexes, the types, the nesting,
the lengths it assumes (3 worlds a wall layout, 3 desire / belief values a scenario, 6 rated
arrangements, 24 worlds a prior, ...) and the ranges (1-based grid coordinates, probabilities in
0..1, desire levels in 1..7). What a schema cannot say, because it spans fields (a scenario's
layout must exist, its cells must lie on the grid, every table of predictions has one row per
beta, a list of probabilities sums to 1), :func:`.checks.check_cross_references` checks, naming the file
and the field.

Speed: the percepts and the reference predictions are big uniform arrays of numbers (28,080 in
``exp1_reference_predictions.json``); ``jsonschema`` checking every number took 0.4-0.5 s for
that file alone, on this project's 2-core test machine. Their schemas in
:data:`DATA_FILE_SCHEMAS` are therefore lean: they describe each array's outermost list (type and
length; ``_number_rows``), and :func:`.checks.check_cross_references` checks the whole array with numpy
(``checks._check_number_array``: the exact shape, every item a JSON number, the range, then sums),
naming the first bad item's field as ``jsonschema`` would (0.05 s for that file, all five files
about 0.2 s, parsing included). :data:`FULL_DATA_FILE_SCHEMAS` has the per-number schemas; the
tests check that both refuse the same corruptions at the same field.
"""

from __future__ import annotations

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

__all__ = ["DATA_FILE_SCHEMAS", "FULL_DATA_FILE_SCHEMAS", "MAX_GRID_SIDE", "MAX_PATH_STEPS", "MAX_SCENARIOS",
           "MODEL_NAMES"]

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
:meth:`.trucks.world.TruckWorlds.from_stimuli`) and where the trucks stand."""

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
"""One watched path (:func:`.trucks.world.stimulus_scenario` reads ``id``, ``world_set``,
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
:func:`.carts.world._build_scene`)."""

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
"""One watched path (:func:`.carts.world._build_scene` reads ``id``, ``model_label``, ``kind``,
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
cost, the discount and the 6 actions (everything :func:`.carts.world._build_scene` and
:func:`.files.exp2_in_release_order` read)."""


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
"""File name -> the schema :func:`.data.files.read_json` checks it against (with
:func:`.checks.check_cross_references`, which checks the big arrays' numbers)."""
FULL_DATA_FILE_SCHEMAS: dict[str, dict] = _schemas(full=True)
"""File name -> the schema with every number of the big arrays checked by ``jsonschema``
(slower; the same files pass and fail as with :data:`DATA_FILE_SCHEMAS` and
:func:`.checks.check_cross_references`)."""
