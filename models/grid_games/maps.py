"""The four grid games of Kleiman-Weiner et al. (2016), Fig. 3: their maps and kinds."""

from __future__ import annotations

from ppl_ige.planning.markov_game import GridMap, MarkovGame, parse_grid

__all__ = ["MAPS", "GAME_KINDS", "make_game"]

MAPS = {
    "A": """
Y . B
. . .
b . y
""",
    "B": """
  Y   B
. b . y .
.   .   .
""",
    "C": """
. .
Y B
""",
    "D": """
        B
B . . b . y . . Y
        Y
""",
}
"""The four games of the paper's Fig. 3 (rows from the top; a cell every second character, so
the goals of B stand over columns 1 and 3: each goal is above the other player, and the two
must pass each other using the alcoves). In C blue starts on the Y goal and yellow on the B
goal (:func:`make_game` sets those starts)."""

GAME_KINDS = {"A": "coordination", "B": "coordination", "C": "dilemma", "D": "dilemma"}
"""A and B are coordination games, C and D social dilemmas (the paper's Fig. 3)."""


def make_game(name: str) -> MarkovGame:
    """Build the grid game ``name`` (a new :class:`MarkovGame` each call; games with the same
    map share cache keys, so plans cached for one serve the other).

    :param name: "A", "B", "C" or "D".
    :returns: the game, with the default rules (discount 0.9, 15 moves a round).
    :raises ValueError: for an unknown name.
    """
    if name not in MAPS:
        raise ValueError(f"unknown grid game {name!r}; choose one of {', '.join(MAPS)}")
    grid = parse_grid(MAPS[name])
    if name == "C":
        grid = GridMap(cells=grid.cells, goals=grid.goals, starts=(grid.goals[1][0], grid.goals[0][0]))
    return MarkovGame(grid, name=name)
