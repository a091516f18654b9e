"""The food-truck world of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017), Experiment 1: the grid,
its moves, what the agent can see, and the observed paths.

An agent on a 15x5 grid wants lunch. Spot 1 at (1,1) always holds the Korean truck (K);
spot 2 at (15,5), behind a wall, holds the Lebanese (L), the Mexican (M) or no truck (the
three worlds). Three wall layouts. Moves stay/W/E/S/N/EAT; EAT at a truck ends the episode
in the absorbing "finished" state. The agent sees spot 2 with the probability that its line
of sight covers the spot's cell (:mod:`ppl_ige.perception`), as in the authors' percept model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ppl_ige.perception import percepts_of_hidden_spot, visibility_map

__all__ = [
    "ACTIONS", "MOVES", "EAT", "WORLDS", "TRUCKS", "PERCEPTS", "TruckWorlds", "Scenario",
    "scenario_from_path", "parse_path", "stimulus_scenario",
]

ACTIONS = ("stay", "W", "E", "S", "N", "EAT")
MOVES = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1), (0, 0))
EAT = 5
WORLDS = ("L", "M", "none")          # what the hidden spot holds
TRUCKS = ("K", "L", "M")
PERCEPTS = ("empty seen", "L seen", "M seen", "not seen")
SPOT_CONTENT = (1, 2, 0)             # percept symbol the hidden spot shows in each world


@dataclass(frozen=True)
class TruckWorlds:
    """The body: a grid with one wall layout per entry of ``walls``, two truck spots, three worlds.

    Cells are numbered ``(x - 1) + nx (y - 1)`` (1-based x, y; x fastest); cell ``nx * ny`` is
    the absorbing "finished" state entered by eating at a truck.

    :param grid_size: (nx, ny).
    :param walls: per layout, the wall cells ((x, y), ...).
    :param known_spot: spot 1 (always truck K).
    :param hidden_spot: spot 2 (L, M or nothing).
    """

    grid_size: tuple = (15, 5)
    walls: tuple = ()
    known_spot: tuple = (1, 1)
    hidden_spot: tuple = (15, 5)

    @staticmethod
    def from_stimuli(stimuli: dict) -> "TruckWorlds":
        """The grid and wall layouts of ``exp1_stimuli.json``.

        :raises ValueError: if the worlds of one layout disagree on its walls.
        """
        layouts = []
        for world_set in stimuli["world_sets"]:
            o = world_set[0]
            (x0, y0), (sx, sy) = o["obst_pose"], o["obst_sz"]
            layouts.append(tuple((x, y) for x in range(x0, x0 + sx) for y in range(y0, y0 + sy)))
            for w in world_set:
                if w["obst_pose"] != o["obst_pose"] or w["obst_sz"] != o["obst_sz"]:
                    raise ValueError("exp1 stimuli: the worlds of a layout must share its walls")
        return TruckWorlds(grid_size=tuple(stimuli["grid_size_xy"]), walls=tuple(layouts))

    @property
    def n_layouts(self) -> int:
        """L, the number of wall layouts."""
        return len(self.walls)

    @property
    def n_cells(self) -> int:
        """Grid cells plus the finished state."""
        return self.grid_size[0] * self.grid_size[1] + 1

    @property
    def finished(self) -> int:
        """The absorbing state's cell index."""
        return self.n_cells - 1

    def cell(self, x: int, y: int) -> int:
        """Cell index of the 1-based grid coordinates (x, y)."""
        return (x - 1) + self.grid_size[0] * (y - 1)

    def xy(self, cell: int) -> tuple:
        """1-based grid coordinates (x, y) of a cell index."""
        return (cell % self.grid_size[0] + 1, cell // self.grid_size[0] + 1)

    def is_wall(self, layout: int, x: int, y: int) -> bool:
        """Whether (x, y) is a wall cell of ``layout``."""
        return (x, y) in self.walls[layout]

    def on_grid(self, x: int, y: int) -> bool:
        """Whether (x, y) lies on the grid."""
        return 1 <= x <= self.grid_size[0] and 1 <= y <= self.grid_size[1]

    def truck_at(self, cell: int, world: int):
        """The truck at ``cell`` in ``world``.

        :returns: its index into :data:`TRUCKS`, or None where there is no truck.
        """
        if cell == self.cell(*self.known_spot):
            return 0
        if cell == self.cell(*self.hidden_spot) and world in (0, 1):
            return world + 1
        return None

    def next_cell(self) -> torch.Tensor:
        """Deterministic moves: walls and edges block; EAT at a truck finishes, elsewhere it
        does nothing; the finished state absorbs.

        :returns: (L, W, C, A) long, the cell reached by action a from cell c in world w.
        """
        L, W, C, A = self.n_layouts, len(WORLDS), self.n_cells, len(ACTIONS)
        out = torch.empty(L, W, C, A, dtype=torch.long)
        for l in range(L):
            for w in range(W):
                for c in range(C):
                    for a, (dx, dy) in enumerate(MOVES):
                        out[l, w, c, a] = self._move(l, w, c, a, dx, dy)
        return out

    def _move(self, l, w, c, a, dx, dy) -> int:
        if c == self.finished:
            return c
        x, y = self.xy(c)
        if self.is_wall(l, x, y):
            return c
        if a == EAT:
            return self.finished if self.truck_at(c, w) is not None else c
        nx, ny = x + dx, y + dy
        if not self.on_grid(nx, ny) or self.is_wall(l, nx, ny):
            return c
        return self.cell(nx, ny)

    def visibility(self) -> torch.Tensor:
        """The chance of seeing the hidden spot from each cell (the fraction of its cell in the
        line of sight; 0 when finished).

        :returns: (L, C) float64.
        """
        rows = [np.append(visibility_map(self.grid_size, walls, self.hidden_spot), 0.0)
                for walls in self.walls]
        return torch.tensor(np.stack(rows))

    def percepts(self) -> torch.Tensor:
        """The percept model P(o | c, w): the spot's content with the chance of seeing it,
        else "not seen".

        :returns: (L, C, W, O) float64, percepts in :data:`PERCEPTS` order.
        """
        v = self.visibility()
        return torch.stack([torch.from_numpy(percepts_of_hidden_spot(v[l].numpy(), SPOT_CONTENT, 3))
                            for l in range(self.n_layouts)])



@dataclass(frozen=True)
class Scenario:
    """One observed path: the layout, the true world, the cells visited and the observed actions.

    :param id: the stimuli file's scenario id (0 for a path of one's own).
    :param layout: 0-based wall layout.
    :param world: 0-based index into :data:`WORLDS` (what the hidden spot holds).
    :param cells: cell indices visited, the first being the start (the finished state may be last).
    :param actions: observed action labels (ACTIONS), one per move: ``len(cells) - 1``.
    """

    id: int
    layout: int
    world: int
    cells: tuple
    actions: tuple


def scenario_from_path(body: TruckWorlds, layout: int, world: int, xy_steps,
                       scenario_id: int = 0) -> Scenario:
    """Validate a path of (x, y) cells (1-based), optionally ending with ``"eat"``, as a Scenario.

    :param layout: 0-based wall layout.
    :param world: 0-based index into :data:`WORLDS`.
    :param xy_steps: the cells, e.g. from :func:`parse_path`.
    :param scenario_id: the id the Scenario carries.
    :raises ValueError: (one line) for a cell off the grid or in a wall, a step that is not a
        single move, eating where there is no truck, or anything after eating.
    """
    if not 0 <= layout < body.n_layouts:
        raise ValueError(f"layout must be 1..{body.n_layouts}, got {layout + 1}")
    if not 0 <= world < len(WORLDS):
        raise ValueError(f"world must be one of {WORLDS}")
    steps = list(xy_steps)
    if not steps or isinstance(steps[0], str):
        raise ValueError("a path starts with a cell x,y")
    cells, actions = [], []
    for i, step in enumerate(steps):
        if isinstance(step, str):
            if step.lower() not in ("eat", "finished"):
                raise ValueError(f"step {i + 1}: unknown step {step!r} (expected x,y or eat)")
            if i != len(steps) - 1:
                raise ValueError(f"step {i + 1}: eat must be the last step")
            if body.truck_at(cells[-1], world) is None:
                x, y = body.xy(cells[-1])
                raise ValueError(f"step {i + 1}: eat at ({x},{y}) where there is no truck "
                                 f"in world {WORLDS[world]}")
            cells.append(body.finished)
            actions.append(EAT)
            continue
        x, y = (int(v) for v in step)
        if not body.on_grid(x, y):
            nx, ny = body.grid_size
            raise ValueError(f"step {i + 1}: cell ({x},{y}) is off the {nx}x{ny} grid")
        if body.is_wall(layout, x, y):
            raise ValueError(f"step {i + 1}: cell ({x},{y}) is inside a wall of layout {layout + 1}")
        if cells:
            px, py = body.xy(cells[-1])
            d = (x - px, y - py)
            if d not in MOVES[:5]:
                raise ValueError(f"step {i + 1}: ({px},{py}) -> ({x},{y}) is not a single move")
            actions.append(MOVES.index(d))
        cells.append(body.cell(x, y))
    return Scenario(id=scenario_id, layout=layout, world=world, cells=tuple(cells), actions=tuple(actions))


def parse_path(text: str) -> list:
    """``"2,2 2,3 eat"`` -> [(2, 2), (2, 3), "eat"].

    :raises ValueError: (one line) on a malformed step or an empty path.
    """
    out = []
    for token in text.replace(";", " ").split():
        if token.lower() == "eat":
            out.append("eat")
            continue
        parts = token.split(",")
        if len(parts) != 2 or not all(p.strip().lstrip("-").isdigit() for p in parts):
            raise ValueError(f"bad path step {token!r}: expected x,y (integers) or eat")
        out.append((int(parts[0]), int(parts[1])))
    if not out:
        raise ValueError("empty path")
    return out


def stimulus_scenario(body: TruckWorlds, s: dict, world: int | None = None) -> Scenario:
    """The Scenario of an ``exp1_stimuli.json`` entry.

    :param s: the entry (``data.scenario(id)``).
    :param world: what the hidden spot holds (0-based), overriding the entry's true world.
    """
    steps = [tuple(p) if not isinstance(p, str) else "eat" for p in s["path_xy"]]
    w = s["true_world"] - 1 if world is None else world
    return scenario_from_path(body, s["world_set"] - 1, w, steps, scenario_id=s["id"])


