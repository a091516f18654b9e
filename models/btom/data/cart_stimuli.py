"""The stimuli of Experiment 2 ("what is where", the food carts) of Baker, Jara-Ettinger, Saxe &
Tenenbaum (2017), built in code from a few rules.

The authors release this experiment only as MATLAB code (github.com/clbaker/BToM, commit
e9ab9c14a23cf2a2e49209ca6b83053be7dc5595, folder ``WhatisWhere/``). :func:`exp2_stimuli` returns
the same dict that the project reads as ``exp2_stimuli.json`` (grid, worlds, percepts, the 19
watched paths, presentation order, the candidate priors, rewards and costs), so that the file can
be written on a user's machine (``json.dump(exp2_stimuli(), f)``).

It follows these files of the authors' repository:

- ``WhatisWhere/model/create_scenario.m``: the grid, the cart spots, the 24 worlds
  (``goal_pose`` x ``goal_open``) and the action sequences of the 19 scenarios;
- ``WhatisWhere/model/pomdpx_state_trans.m``, ``WhatisWhere/model/update_location.m``,
  ``WhatisWhere/model/pomdpx_obs_func.m``, ``WhatisWhere/model/pomdpx_reward_func.m``: moves,
  entering, eating, what is seen from where, rewards and costs;
- ``WhatisWhere/model/false_belief_set.m``, ``WhatisWhere/model/false_belief_set_train.m``: the
  22 test and 10 training priors of the agent;
- ``WhatisWhere/model/true_belief_set.m``, ``WhatisWhere/model/true_belief_set_train.m``: the
  TrueBelief alternative's priors;
- ``WhatisWhere/model/observer.m``, ``WhatisWhere/btom_parameters.m``,
  ``WhatisWhere/nocost_parameters.m``, ``WhatisWhere/truebelief_parameters.m``: the observer's
  priors and the parameters;
- ``WhatisWhere/run_btom.m`` (``RealOrder``), ``WhatisWhere/run_btom_train.m``,
  ``WhatisWhere/run_truebelief.m``, ``WhatisWhere/bscv_analysis.m``,
  ``WhatisWhere/run_motionheuristic.R``, ``WhatisWhere/README.txt``: presentation order and
  conventions.

Indices are 1-based as in MATLAB: cell x + 6 (y - 1), y = 1 the corridor; states 19 (limbo
before entering), 20 (just ate), 21 (finished); worlds 1..24; actions 1..6 = Le, Ri, Up, Do, Ca, St.
"""

from __future__ import annotations

__all__ = ["exp2_stimuli"]

from .cart_layout import (  # noqa: F401 - the layout's names stay importable here, as before the split
    ACTION_COST,
    ACTIONS,
    BETA_START,
    BETA_STEP,
    BETA_STOP,
    CARTS,
    CASH,
    DISCOUNT,
    ENTER,
    ENTRY_CELL,
    EXTRA_STATES,
    FINISHED,
    GOAL_OPEN,
    GOAL_POSE,
    HEIGHT,
    LABEL_TO_ACTION,
    LIMBO,
    OBSTACLE_RECTS,
    PRIOR_BASE,
    PRIOR_GENERAL_BOOST,
    PRIOR_SPECIFIC_BOOST,
    RATED_ARRANGEMENTS,
    REAL_ORDER,
    REWARDS,
    SCENARIOS,
    SOURCE_FILES,
    SPOT_POSITION,
    SPOT_WORD,
    SPOTS,
    TRAIN_PRIOR_BASE,
    TRAIN_PRIOR_BOOST,
    WIDTH,
    arrangement_code,
    arrangement_of_pose,
    cell_index,
    cell_record,
    cell_xy,
    free_cells,
    layout_rows,
    open_flag,
    spot_code,
    step,
    visible_spot,
    walk,
    wall_cells,
)


def build_worlds() -> list[dict]:
    """The 24 worlds: arrangement k (``GOAL_POSE``) major, open/closed combination j (``GOAL_OPEN``) minor."""
    worlds = []
    for k, (a_spot, b_spot) in enumerate(GOAL_POSE, start=1):
        arrangement = arrangement_of_pose(a_spot, b_spot)
        cart_at_spot = {str(s): c for s, c in zip(SPOTS, arrangement)}
        spot_of_cart = {c: SPOTS[arrangement.index(c)] for c in CARTS}
        for j, (a_open, b_open) in enumerate(GOAL_OPEN, start=1):
            worlds.append({
                "w": len(worlds) + 1,
                "code": f"a{spot_code(a_spot)}{open_flag(a_open)}b{spot_code(b_spot)}{open_flag(b_open)}",
                "arrangement": arrangement,
                "cart_at_spot": cart_at_spot,
                "spot_of_cart": spot_of_cart,
                "open": {"A": a_open, "B": b_open, "C": True},
                "goal_pose_index": k,
                "goal_open_index": j,
                "rated_arrangement": f"w{RATED_ARRANGEMENTS.index(arrangement) + 1}",
            })
    return worlds


def build_rated_arrangements(worlds: list[dict]) -> list[dict]:
    """w1..w6: each rated arrangement with the 4 worlds that have it."""
    return [{"id": f"w{j}", "arrangement": arr, "code": arrangement_code(arr),
             "cart_at_spot": {str(s): c for s, c in zip(SPOTS, arr)},
             "worlds": [w["w"] for w in worlds if w["arrangement"] == arr]}
            for j, arr in enumerate(RATED_ARRANGEMENTS, start=1)]


def observation_labels() -> list[str]:
    """The six percepts: A, B open or closed, then C, then nothing."""
    labels = [f"{c.lower()}{open_flag(o)} ({c}, {'open' if o else 'closed'})"
              for c in "AB" for o in (True, False)]
    return labels + ["c (C; always open)", "NULL (nothing visible)"]


def worlds_where(worlds: list[dict], cart: str, spot: int, is_open: bool | None = None) -> list[int]:
    """The worlds with ``cart`` at ``spot`` (and open / closed, unless ``is_open`` is None)."""
    return [w["w"] for w in worlds
            if w["spot_of_cart"][cart] == spot and (is_open is None or w["open"][cart] == is_open)]


def boosted_dist(n: int, boosted: list[int], base: float, boost: float,
                 support: list[int] | None = None) -> list[float]:
    """A prior over ``n`` worlds: ``base`` on each world of ``support`` (all if None), plus ``boost``
    on ``boosted``. Sums are rounded to 12 decimals, giving the decimals the authors typed (0.4, not
    0.39999999999999997)."""
    support_set = set(range(1, n + 1)) if support is None else set(support)
    return [round(base + (boost if w in boosted else 0.0), 12) if w in support_set else 0.0
            for w in range(1, n + 1)]


def uniform_dist(n: int, support: list[int]) -> list[float]:
    """Uniform over ``support`` among ``n`` worlds."""
    return [1.0 / len(support) if w in support else 0.0 for w in range(1, n + 1)]


def build_agent_priors(worlds: list[dict]) -> list[dict]:
    """false_belief_set.m: uniform, then A / B open or closed at each spot (4 worlds each), then C,
    A, B at each spot (8 worlds each)."""
    n = len(worlds)
    priors = [{"code": "uniform", "description": "uniform", "boosted_worlds": [],
               "dist": uniform_dist(n, list(range(1, n + 1)))}]
    for cart in "AB":
        for spot in SPOTS:
            for is_open in (True, False):
                where = f"{SPOT_WORD[spot]} spot {spot}" if cart == "A" else str(spot)
                boosted = worlds_where(worlds, cart, spot, is_open)
                priors.append({"code": f"{cart.lower()}{spot_code(spot)}{open_flag(is_open)}",
                               "description": f"{cart} {'open' if is_open else 'closed'} at {where}",
                               "boosted_worlds": boosted,
                               "dist": boosted_dist(n, boosted, PRIOR_BASE, PRIOR_SPECIFIC_BOOST)})
    for cart in "CAB":
        for spot in SPOTS:
            boosted = worlds_where(worlds, cart, spot)
            either = "" if cart == "C" else " (open or closed)"
            priors.append({"code": f"{cart.lower()}{spot_code(spot)}",
                           "description": f"{cart} at {spot}{either}", "boosted_worlds": boosted,
                           "dist": boosted_dist(n, boosted, PRIOR_BASE, PRIOR_GENERAL_BOOST)})
    return [{"id": i, **p} for i, p in enumerate(priors, start=1)]


def all_open_worlds(worlds: list[dict]) -> list[int]:
    """The worlds where every cart is open."""
    return [w["w"] for w in worlds if all(w["open"].values())]


def build_agent_priors_train(worlds: list[dict]) -> list[dict]:
    """false_belief_set_train.m: over the all-open worlds only, uniform, then A, B, C at each spot."""
    n, support = len(worlds), all_open_worlds(worlds)
    priors = [{"description": "uniform over all-open worlds", "boosted_worlds": [],
               "dist": uniform_dist(n, support)}]
    for cart in CARTS:
        for spot in SPOTS:
            boosted = [w for w in worlds_where(worlds, cart, spot) if w in support]
            priors.append({"description": f"{cart} at {spot}", "boosted_worlds": boosted,
                           "dist": boosted_dist(n, boosted, TRAIN_PRIOR_BASE, TRAIN_PRIOR_BOOST, support)})
    return [{"id": i, **p} for i, p in enumerate(priors, start=1)]


def build_true_belief_priors(worlds: list[dict]) -> list[dict]:
    """true_belief_set.m / _train.m: per arrangement (``GOAL_POSE`` order), uniform over its 4 worlds
    (test) or all mass on its all-open world (train)."""
    n, out = len(worlds), []
    for k, pose in enumerate(GOAL_POSE, start=1):
        arrangement = arrangement_of_pose(*pose)
        members = [w["w"] for w in worlds if w["goal_pose_index"] == k]
        out.append({"id": k, "arrangement": arrangement, "worlds": members,
                    "dist_test": uniform_dist(n, members),
                    "dist_train": uniform_dist(n, [m for m in members if m in all_open_worlds(worlds)])})
    return out


def build_scenarios(worlds: list[dict]) -> list[dict]:
    """The 19 scenarios: paths walked from their actions, labels, and the rows of the people's data."""
    train_open = all_open_worlds(worlds)
    out, counts = [], {"train": 0, "test": 0}
    for m, (kind, spelled) in enumerate(SCENARIOS, start=1):
        phase = "train" if kind == "train" else "test"
        counts[phase] += 1
        actions = [LABEL_TO_ACTION[label] for label in spelled.split()]
        states = walk(actions)
        final = actions[-1]
        prior = (f"uniform over the {len(train_open)} all-open worlds [{','.join(map(str, train_open))}]"
                 if phase == "train" else f"uniform over {len(worlds)} worlds")
        out.append({
            "id": m,
            "model_label": f"{phase} path {counts[phase]}",
            "kind": kind,
            "csv_row": REAL_ORDER[m - 1],
            "actions": actions,
            "action_labels": spelled.split(),
            "path_states": states,
            "path_cells": [cell_record(s) for s in states[1:]],
            "n_moves_after_entry": len(actions) - 1,
            "final_action": final,
            "final_action_label": ACTIONS[final - 1][0],
            "destination_spot": visible_spot(states[-1]) if final == LABEL_TO_ACTION["Do"] else None,
            "observer_world_prior": prior,
            "true_world": None,
        })
    return out


def build_presentation_order(scenarios: list[dict]) -> dict:
    """``RealOrder``, its inverse, and which rows of the people's data are complete / incomplete paths."""
    inverse = [0] * len(REAL_ORDER)
    for m, row in enumerate(REAL_ORDER, start=1):
        inverse[row - 1] = m
    return {
        "RealOrder": list(REAL_ORDER),
        "csv_row_of_model_scenario": list(REAL_ORDER),
        "model_scenario_of_csv_row": inverse,
        "meaning": "entry m of 'scenarios' (model scenario m) is row RealOrder[m] of carts-mean.csv and the "
                   "RealOrder[m]-th row of every subject's block of 19 rows in carts.csv",
        "csv_rows_complete": sorted(s["csv_row"] for s in scenarios if s["kind"] == "complete"),
        "csv_rows_incomplete": sorted(s["csv_row"] for s in scenarios if s["kind"] == "incomplete"),
    }


def beta_values_spec() -> str:
    """The MATLAB range of the rationality parameter β and its length."""
    n = round((BETA_STOP - BETA_START) / BETA_STEP) + 1
    return f"{BETA_START:g}:{BETA_STEP:g}:{BETA_STOP:g} ({n} values)"


def _conventions() -> dict:
    """The ``conventions`` entry of :func:`exp2_stimuli`."""
    return {
        "indices": "1-based as in the MATLAB code; cell = x + 6*(y-1) with x = 1..6 from the left and "
                   "y = 1..3, y = 1 being the corridor",
        "orientation": "y increases downward in the model (Up lowers y) and the carts stand in row 3; "
                       "README.txt notes that the stimuli draw the middle hallway (4-10-16) upward from "
                       "the corridor, which changes nothing about the connections",
        "states": "the observable POMDP state is 1..21: cells 1-18 (six of them walls), 19 before "
                  "entering, 20 right after eating, 21 done (absorbing)",
        "world": "the hidden world 1..24 (6 arrangements times 4 open/closed settings of A and B) "
                 "stays fixed during an episode",
        "open_flag": "'e' marks an open cart and 'f' a closed one (README.txt: once 'empty'/'full'); "
                     "C is open in every world",
    }


def _grid() -> dict:
    """The ``grid`` entry of :func:`exp2_stimuli`."""
    return {
        "width": WIDTH, "height": HEIGHT,
        "free_cells": [cell_record(i) for i in free_cells()],
        "wall_cells": [cell_record(i) for i in wall_cells()],
        "obstacle_rects": [dict(r) for r in OBSTACLE_RECTS],
        "layout_rows": layout_rows(),
        "extra_states": {str(k): v for k, v in EXTRA_STATES.items()},
        "moves": "moves never fail (p_action_fail = 0); stepping into a wall or off the grid keeps "
                 "the agent where it is",
    }


def _visibility(observations: list[str]) -> dict:
    """The ``visibility`` entry of :func:`exp2_stimuli`."""
    return {
        "rule": "the agent sees the cart on the spot at the bottom of the column it stands in (x = 1, 4, "
                "6 see spots 13, 16, 18), from the corridor cell at the hallway's mouth down to the "
                "spot; corridor cells 2, 3, 5 and states 19-21 see nothing; obs_noise = 0",
        "per_cell": [{**cell_record(i), "visible_spot": visible_spot(i)} for i in free_cells()],
        "observations": [{"o": o, "label": label} for o, label in enumerate(observations, start=1)],
        "obs_timing": "the percept is a function of the world and the state reached by the move, so "
                      "the middle cart is seen as soon as the agent enters on cell 4",
    }


def exp2_stimuli() -> dict:
    """Experiment 2's stimuli as the dict of ``exp2_stimuli.json`` (without its "checks" entry)."""
    worlds = build_worlds()
    scenarios = build_scenarios(worlds)
    agent_priors = build_agent_priors(worlds)
    observations = observation_labels()
    return {
        "source": {"repo": "github.com/clbaker/BToM", "commit": "e9ab9c14a23cf2a2e49209ca6b83053be7dc5595",
                   "folder": "WhatisWhere/", "files": list(SOURCE_FILES)},
        "conventions": _conventions(),
        "grid": _grid(),
        "cart_spots": [{"spot": k, "code": spot_code(s), **cell_record(s),
                        "stimulus_position": SPOT_POSITION[s]} for k, s in enumerate(SPOTS, start=1)],
        "entry": {"limbo_state": LIMBO, "enter_action": ENTER, "enter_action_label": ACTIONS[ENTER - 1][0],
                  "first_cell": cell_record(step(LIMBO, ENTER)),
                  "note": "in state 19 only action 6 does something: it puts the agent on cell 4; "
                          "actions 1-5 leave it in 19"},
        "worlds": worlds,
        "rated_arrangements": build_rated_arrangements(worlds),
        "rated_arrangements_note": "an arrangement string lists the carts at the left (13), middle/top (16) "
                                   "and right (18) spots; the model's rating of arrangement j sums the "
                                   "posterior over its worlds; carts.csv columns w1..w6 follow this order",
        "visibility": _visibility(observations),
        "scenarios": scenarios,
        "presentation_order": build_presentation_order(scenarios),
        "agent_priors": {
            "definition": "each prior is the agent's starting belief over the 24 worlds: 0.01 on every "
                          "world plus 0.19 on the 4 worlds of a specific set (giving 0.20) or 0.095 on "
                          "the 8 worlds of a general set (giving 0.105); prior 1 is uniform (1/24). The "
                          ".pomdpx files hold them rounded to 6 decimals",
            "observer_prior_over_agent_priors": f"uniform 1/{len(agent_priors)}, independent of world "
                                                f"(run_btom.m bpb)",
            "observer_prior_over_worlds": f"uniform 1/{len(worlds)} for the "
                                          f"{sum(s['kind'] != 'train' for s in scenarios)} test scenarios",
            "priors": agent_priors,
        },
        "agent_priors_train": {
            "definition": "false_belief_set_train.m: 10 priors restricted to the all-open worlds "
                          "[1,5,9,13,17,21]: 0.05 on each plus 0.35 on 2 of them (giving 0.40), prior 1 "
                          "uniform (1/6); the 3 training scenarios use them with a uniform observer prior "
                          "over those worlds and 1/10 on each prior",
            "priors": build_agent_priors_train(worlds),
        },
        "true_belief_model_priors": {
            "definition": "true_belief_set.m / _train.m (the TrueBelief alternative): prior k spreads "
                          "evenly over the 4 worlds of arrangement goal_pose{k} (test) or puts all mass "
                          "on its all-open world (train); the observer ties prior k to those worlds (bpb)",
            "priors": build_true_belief_priors(worlds),
        },
        "rewards": {**REWARDS, "when": "paid on the move into state 20, i.e. when eating at a spot whose "
                                       "cart is open"},
        "action_cost": {**ACTION_COST, "when": "charged for every action in states 1-20 (limbo, entering "
                                               "and state 20 included) and not in 21; equal for all 6 "
                                               "actions"},
        "discount": DISCOUNT,
        "actions": [{"a": a, "label": label, "dxdy": list(dxdy), "meaning": meaning}
                    for a, (label, dxdy, meaning) in enumerate(ACTIONS, start=1)],
        "other_parameters": {"p_action_fail": 0.0, "obs_noise": 0.0, "beta_values": beta_values_spec(),
                             "n_obs": len(observations)},
    }
