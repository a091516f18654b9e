"""The layout of Experiment 2 (the food carts) as the authors' MATLAB code sets it up
(github.com/clbaker/BToM, ``WhatisWhere/model/create_scenario.m``, ``pomdpx_state_trans.m``,
``update_location.m``): the 6x3 grid and its walls, the cart spots, the states before and after
the walk, the six actions, the 24 worlds' poses, the 19 scenarios' action sequences, their
presentation order, rewards, costs and discount, and the moves on the grid. :mod:`.cart_stimuli`
builds the file ``exp2_stimuli.json`` from them.

Indices are 1-based as in MATLAB: cell x + 6 (y - 1), y = 1 the corridor; states 19 (limbo
before entering), 20 (just ate), 21 (finished); worlds 1..24; actions 1..6 = Le, Ri, Up, Do, Ca, St.
"""

from __future__ import annotations

WIDTH, HEIGHT = 6, 3
OBSTACLE_RECTS = ({"x": 2, "y": 2, "w": 2, "h": 2}, {"x": 5, "y": 2, "w": 1, "h": 2})
CARTS = ("A", "B", "C")
SPOTS = (13, 16, 18)
SPOT_POSITION = {13: "left", 16: "top (middle hallway; README.txt: drawn going upward in the stimuli)",
                 18: "right"}
SPOT_WORD = {13: "left", 16: "middle", 18: "right"}
LIMBO, CASH, FINISHED = 19, 20, 21
EXTRA_STATES = {LIMBO: "start/limbo (agent outside the world)",
                CASH: "cash (entered after eating at an open cart)",
                FINISHED: "finished (absorbing)"}
ENTRY_CELL = 4

ACTIONS = (("Le", (-1, 0), "step one cell to the left"),
           ("Ri", (1, 0), "step one cell to the right"),
           ("Up", (0, -1), "step one row up, toward the corridor"),
           ("Do", (0, 1), "step one row down, into a hallway toward its cart spot"),
           ("Ca", (0, 0), "eat: on a spot whose cart is open the agent is paid and moves to state 20, "
                          "then to 21; anywhere else nothing happens"),
           ("St", (0, 0), "enter the world: from the limbo state 19 to the entry cell 4; nothing elsewhere"))
LABEL_TO_ACTION = {label: a for a, (label, _, _) in enumerate(ACTIONS, start=1)}
ENTER = LABEL_TO_ACTION["St"]

# create_scenario.m: goal_pose{k} = (spot of A, spot of B); C takes the remaining spot.
GOAL_POSE = ((16, 13), (16, 18), (13, 16), (13, 18), (18, 16), (18, 13))
# goal_open{j} = (A open, B open); C is always open.
GOAL_OPEN = ((True, True), (True, False), (False, True), (False, False))
# The order of the six rated arrangements (w1..w6, columns of carts.csv): carts at spots 13, 16, 18.
RATED_ARRANGEMENTS = ("CAB", "BAC", "CBA", "ABC", "BCA", "ACB")

# The 19 scenarios of create_scenario.m, as (kind, actions); model labels count within train / test.
SCENARIOS = (
    ("train", "St Do"),
    ("train", "St Ri Ri Do"),
    ("train", "St Ri Ri Le Le Le Le Le Do"),
    ("complete", "St Do"),
    ("complete", "St Ri Ri Do"),
    ("complete", "St Le Le Le Do"),
    ("complete", "St Ri Ri Le Le Do"),
    ("complete", "St Ri Ri Le Le Le Le Le Ri Ri Ri Do"),
    ("complete", "St Le Le Le Ri Ri Ri Do"),
    ("complete", "St Ri Ri Le Le Le Le Le Do"),
    ("complete", "St Le Le Le Ri Ri Ri Ri Ri Do"),
    ("complete", "St Le Le Le Ri Ri Ri Ri Ri Le Le Le Le Le Do"),
    ("incomplete", "St Ri"),
    ("incomplete", "St Le"),
    ("incomplete", "St Ri Ri Le"),
    ("incomplete", "St Le Le Le Ri"),
    ("incomplete", "St Ri Ri Le Le Le"),
    ("incomplete", "St Le Le Le Ri Ri Ri Ri"),
    ("incomplete", "St Ri Ri Le Le Le Le Le Ri Ri Ri"),
)
# run_btom.m: model scenario m is row RealOrder[m] of the people's data.
REAL_ORDER = (1, 2, 3, 4, 6, 14, 8, 10, 18, 9, 17, 19, 7, 13, 5, 15, 11, 16, 12)

PRIOR_BASE, PRIOR_SPECIFIC_BOOST, PRIOR_GENERAL_BOOST = 0.01, 0.19, 0.095
TRAIN_PRIOR_BASE, TRAIN_PRIOR_BOOST = 0.05, 0.35
REWARDS = {"A": 300, "B": 100, "C": 5}
ACTION_COST = {"BToM": 1, "TrueBelief": 1, "NoCost": 0}
DISCOUNT = 0.9999
BETA_START, BETA_STEP, BETA_STOP = 0.25, 0.25, 5.0

SOURCE_FILES = (
    "model/create_scenario.m", "model/pomdpx_obs_func.m", "model/pomdpx_state_trans.m",
    "model/pomdpx_reward_func.m", "model/false_belief_set.m", "model/false_belief_set_train.m",
    "model/true_belief_set.m", "model/true_belief_set_train.m", "model/observer.m",
    "model/update_location.m", "btom_parameters.m", "nocost_parameters.m", "truebelief_parameters.m",
    "run_btom.m", "run_btom_train.m", "run_truebelief.m", "bscv_analysis.m", "run_motionheuristic.R",
    "README.txt", "Data/*/policies/*.pomdpx (cross-check)",
)


def cell_index(x: int, y: int) -> int:
    """The 1-based cell index of column ``x``, row ``y``."""
    return x + WIDTH * (y - 1)


def cell_xy(idx: int) -> tuple[int, int]:
    """The (x, y) of a cell index."""
    return (idx - 1) % WIDTH + 1, (idx - 1) // WIDTH + 1


def cell_record(idx: int) -> dict:
    """``{"idx", "x", "y"}`` of a cell."""
    x, y = cell_xy(idx)
    return {"idx": idx, "x": x, "y": y}


def wall_cells() -> list[int]:
    """The cells covered by the obstacle rectangles, in index order."""
    walls = {cell_index(r["x"] + i, r["y"] + j)
             for r in OBSTACLE_RECTS for i in range(r["w"]) for j in range(r["h"])}
    return sorted(walls)


def free_cells() -> list[int]:
    """The cells that are not walls, in index order."""
    walls = set(wall_cells())
    return [i for i in range(1, WIDTH * HEIGHT + 1) if i not in walls]


def layout_rows() -> list[str]:
    """One string per row: the free cells' indices, '#' for walls."""
    walls = set(wall_cells())
    return [" ".join("#" if cell_index(x, y) in walls else str(cell_index(x, y)) for x in range(1, WIDTH + 1))
            for y in range(1, HEIGHT + 1)]


def spot_code(spot: int) -> str:
    """The one-character code of a cart spot in the authors' names ("3", "6", "8")."""
    return str(spot % 10)


def open_flag(is_open: bool) -> str:
    """'e' for an open cart, 'f' for a closed one (the authors' 'empty' / 'full')."""
    return "e" if is_open else "f"


def visible_spot(idx: int) -> int | None:
    """The cart spot seen from a cell: the spot at the bottom of the cell's column, if any."""
    x, _ = cell_xy(idx)
    return next((s for s in SPOTS if cell_xy(s)[0] == x), None)


def step(state: int, action: int) -> int:
    """The state after ``action`` (1..6) in ``state`` on a walk that does not eat.

    Entering takes limbo to the entry cell; a move into a wall or off the grid stays put; eating
    and entering are no-ops in a cell (the paths never eat).
    """
    if state == LIMBO:
        return ENTRY_CELL if action == ENTER else LIMBO
    dx, dy = ACTIONS[action - 1][1]
    x, y = cell_xy(state)
    x, y = x + dx, y + dy
    if not (1 <= x <= WIDTH and 1 <= y <= HEIGHT) or cell_index(x, y) in wall_cells():
        return state
    return cell_index(x, y)


def walk(actions: list[int]) -> list[int]:
    """The states visited from limbo on, one more than there are actions."""
    states = [LIMBO]
    for a in actions:
        states.append(step(states[-1], a))
    return states


def arrangement_of_pose(a_spot: int, b_spot: int) -> str:
    """The carts at spots 13, 16, 18 when A stands at ``a_spot`` and B at ``b_spot``."""
    at = {a_spot: "A", b_spot: "B"}
    return "".join(at.get(s, "C") for s in SPOTS)


def arrangement_code(arrangement: str) -> str:
    """The authors' code of an arrangement, e.g. "a6b3" (A at 16, B at 13)."""
    spot = {cart: s for cart, s in zip(arrangement, SPOTS)}
    return f"a{spot_code(spot['A'])}b{spot_code(spot['B'])}"
