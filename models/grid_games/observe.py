"""An observer's judgments of a recorded grid-game match (Kleiman-Weiner et al. 2016).

A recorded match is the JSON ``ppl-ige grid-game GAME --json`` prints, or any file with the
same ``"rounds"`` and their ``"moves"``: each move a pair ``[blue, yellow]`` of action names
(``N``, ``S``, ``E``, ``W``, ``stay``, any case) or indices 0-4. A round's ``"states"`` (the
joint state before each move) may be left out: they are then replayed from the game's start
through its rules, which is possible only while no move is a contest (both players moving
into one cell, whose winner the moves do not say).

:func:`judgments` runs :func:`~.play.observe_match` on it: after every move, the observer's
P(blue cooperates) and P(yellow cooperates) in that round, by the model the players use.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from ppl_ige.planning.markov_game import ACTIONS, MarkovGame

from .constants import NORM_WEIGHT

__all__ = ["RecordedMatch", "Judgment", "read_recorded_match", "parse_recorded_match", "judgments"]

_ACTION_INDEX = {name.upper(): i for i, name in enumerate(ACTIONS)}


@dataclass
class RecordedMatch:
    """A recorded match, checked against its game.

    :param game: the game's name as the file gives it, or None (the file does not say).
    :param lesion: the file's ``"lesion"`` (the players' lesion), or None.
    :param rounds: R pairs ``(states (T,) int, moves (T, 2) int)``.
    """

    game: str | None
    lesion: str | None = None
    rounds: list = field(default_factory=list)


@dataclass(frozen=True)
class Judgment:
    """The observer's judgment after one move.

    :param round: the round, from 0.
    :param move: the move within the round, from 0.
    :param actions: (blue's, yellow's) action names.
    :param p_blue: P(blue cooperates in the round | moves so far).
    :param p_yellow: P(yellow cooperates in the round | moves so far).
    """

    round: int
    move: int
    actions: tuple
    p_blue: float
    p_yellow: float


def _action(value, where: str) -> int:
    if isinstance(value, str) and value.upper() in _ACTION_INDEX:
        return _ACTION_INDEX[value.upper()]
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(ACTIONS):
        return value
    raise ValueError(f"{where}: unknown action {value!r}; use one of {', '.join(ACTIONS)} or 0-4")


def _outcomes(game: MarkovGame, state: int, a0: int, a1: int):
    """The possible next states of one joint move: [(next_state, probability > 0), ...]."""
    cells = game.state_cells[state]
    ends, prob = game.outcomes(cells[0], cells[1], a0, a1)
    out = []
    for end, p in zip(ends, prob):
        if p > 0:
            entered = (end != cells) & game.is_goal[np.arange(2), end]
            out.append((game.terminal if entered.any() else game.state_index(end[0], end[1]), float(p)))
    return out


def _replay(game: MarkovGame, moves: np.ndarray, where: str) -> np.ndarray:
    """The states before each move, replayed from the start (no contest allowed)."""
    s, states = game.start_state, []
    for t, (a0, a1) in enumerate(moves):
        if s == game.terminal:
            raise ValueError(f"{where}, move {t}: moves continue after the round ended (a goal was entered)")
        states.append(s)
        nxt = _outcomes(game, s, int(a0), int(a1))
        if len(nxt) > 1:
            raise ValueError(f"{where}, move {t}: a contest ({ACTIONS[a0]}, {ACTIONS[a1]}) whose winner "
                             "the file does not say; include the round's \"states\" (grid-game --json "
                             "writes them)")
        s = nxt[0][0]
    return np.array(states, dtype=int)


def _check_states(game: MarkovGame, states, moves: np.ndarray, where: str) -> np.ndarray:
    """The file's states, checked: valid, from the start, and each reachable by the moves."""
    if not isinstance(states, list) or len(states) != len(moves):
        n = len(states) if isinstance(states, list) else "not a list"
        raise ValueError(f"{where}: \"states\" must list one state per move ({len(moves)}), got {n}")
    for t, s in enumerate(states):
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < game.terminal:
            raise ValueError(f"{where}, move {t}: state {s!r} is not a state of game {game.name} "
                             f"(an integer in 0..{game.terminal - 1})")
    if states[0] != game.start_state:
        raise ValueError(f"{where}: the first state is {states[0]}, not the game's start {game.start_state}")
    for t in range(len(moves)):
        nxt = [s for s, _ in _outcomes(game, states[t], int(moves[t, 0]), int(moves[t, 1]))]
        if t + 1 < len(moves):
            if all(s == game.terminal for s in nxt):
                raise ValueError(f"{where}, move {t + 1}: moves continue after the round ended "
                                 "(a goal was entered)")
            if states[t + 1] not in nxt:
                raise ValueError(f"{where}, move {t + 1}: state {states[t + 1]} cannot follow state "
                                 f"{states[t]} and moves ({ACTIONS[moves[t, 0]]}, {ACTIONS[moves[t, 1]]})")
    return np.array(states, dtype=int)


def parse_recorded_match(data, game: MarkovGame | None = None, game_name: str | None = None) -> RecordedMatch:
    """Check a recorded match already read from JSON (see :func:`read_recorded_match`).

    :param data: the decoded JSON.
    :param game: the game to check it against (default: ``make_game`` of the file's ``"game"``).
    :param game_name: the game's name, when ``game`` is given (default ``game.name``).
    :returns: the :class:`RecordedMatch`.
    :raises ValueError: (one line) for anything that is not a valid match of the game.
    """
    if not isinstance(data, dict) or not isinstance(data.get("rounds"), list):
        raise ValueError("the file has no \"rounds\" list (expected the JSON grid-game --json prints)")
    named = data.get("game")
    if named is not None and not isinstance(named, str):
        raise ValueError(f"\"game\" must be a game's name, got {named!r}")
    if game is None:
        if named is None:
            raise ValueError("the file does not say its \"game\"; name the game")
        from .maps import make_game

        game, game_name = make_game(named), named
    game_name = game.name if game_name is None else game_name
    if named is not None and named != game_name:
        raise ValueError(f"the file is a match of game {named!r}, not of game {game_name!r}")
    if not data["rounds"]:
        raise ValueError("the file's \"rounds\" list is empty")
    lesion = data.get("lesion")
    rounds = []
    for r, rnd in enumerate(data["rounds"]):
        where = f"round {r}"
        if not isinstance(rnd, dict) or not isinstance(rnd.get("moves"), list):
            raise ValueError(f"{where} has no \"moves\" list")
        if not rnd["moves"]:
            raise ValueError(f"{where} has no moves")
        if len(rnd["moves"]) > game.max_moves:
            raise ValueError(f"{where}: {len(rnd['moves'])} moves continue after the round ended "
                             f"(a round is at most {game.max_moves} moves)")
        moves = []
        for t, pair in enumerate(rnd["moves"]):
            if not isinstance(pair, list) or len(pair) != 2:
                raise ValueError(f"{where}, move {t}: expected a pair [blue, yellow] of actions, "
                                 f"got {pair!r}")
            moves.append([_action(a, f"{where}, move {t}") for a in pair])
        moves = np.array(moves, dtype=int)
        if rnd.get("states") is None:
            states = _replay(game, moves, where)
        else:
            states = _check_states(game, rnd["states"], moves, where)
        rounds.append((states, moves))
    return RecordedMatch(game=named, lesion=lesion if isinstance(lesion, str) else None, rounds=rounds)


@functools.cache
def recorded_match_schema() -> dict:
    """The JSON Schema of a recorded match file: ``"rounds"`` (1 to the command's most rounds),
    each with ``"moves"`` (pairs of actions, by name or 0-4) and optionally ``"states"`` (one
    whole number per move); ``"game"`` and ``"lesion"`` optional; other keys (the rest of what
    ``grid-game --json`` prints) allowed. What it cannot say (a state that cannot follow the
    last, moves after a goal) :func:`parse_recorded_match` checks with the game."""
    from ppl_ige.validation.schema_parts import array, integer, nullable, one_of_values, text, vector

    from .constants import MAX_ROUNDS
    from .maps import GAME_KINDS

    names = list(dict.fromkeys([*ACTIONS, *(a.lower() for a in ACTIONS)]))
    action = {"anyOf": [one_of_values(names), integer(0, len(ACTIONS) - 1)],
              "description": f"an action ({', '.join(ACTIONS)} or 0-{len(ACTIONS) - 1})"}
    rnd = {"type": "object", "required": ["moves"],
           "properties": {"moves": array(vector(2, action, "a pair [blue, yellow] of actions"), 1, 10_000,
                                         "a list of moves, each a pair [blue, yellow] of actions"),
                          "states": nullable(array(integer(0, None, "a state"), 1, 10_000,
                                                   "one state per move"))},
           "description": 'a round {"moves": [...], "states": [...]}'}
    return {"type": "object", "required": ["rounds"],
            "properties": {"rounds": array(rnd, 1, MAX_ROUNDS, f"a list of 1..{MAX_ROUNDS} rounds"),
                           "game": one_of_values(sorted(GAME_KINDS), "a game's name"),
                           "lesion": nullable(text(100, "a lesion's name"))},
            "description": 'a recorded match {"game", "rounds": [{"moves": [...]}, ...]}'}


def read_recorded_match(path, game: MarkovGame | str | None = None) -> RecordedMatch:
    """Read and check a recorded match: the JSON ``ppl-ige grid-game --json`` prints, or any
    file with its ``"rounds"`` and their ``"moves"`` (``"states"`` optional when no move is a
    contest).

    :param path: the file.
    :param game: the game (a :class:`MarkovGame` or a name "A" to "D"; default the file's ``"game"``).
    :returns: the :class:`RecordedMatch`.
    :raises ValueError: (one line) for a file that cannot be read or is not a valid match of the game.
    """
    from ppl_ige.validation import read_json_file

    data = read_json_file(path, recorded_match_schema(), "recorded match")
    name = None
    if isinstance(game, str):
        from .maps import make_game

        game, name = make_game(game), game
    try:
        return parse_recorded_match(data, game, name)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def judgments(tables, recorded: RecordedMatch, *, lesion: str | None = None, prior: float = 0.5,
              norm_weight: float = NORM_WEIGHT, bargain: bool = True, rule=None):
    """The observer's judgments of a recorded match, move by move (:func:`~.play.observe_match`).

    :param tables: the game's :class:`~.policies.PolicyTables` (beta and k are the model's).
    :param recorded: the :class:`RecordedMatch`.
    :param lesion, prior, norm_weight, bargain, rule: the observer's model, as for
        :func:`~.play.play_match`.
    :returns: ``(rows, ws)``: one :class:`Judgment` per move, in order, and the (R,) group
        weights the observer inferred for each round.
    """
    from .play import observe_match

    result, ws = observe_match(tables, recorded.rounds, lesion=lesion, prior=prior, norm_weight=norm_weight,
                               bargain=bargain, rule=rule)
    rows = []
    for r, ((_, moves), trace) in enumerate(zip(recorded.rounds, result.traces)):
        for t, (pair, p) in enumerate(zip(moves.tolist(), trace)):
            rows.append(Judgment(round=r, move=t, actions=(ACTIONS[pair[0]], ACTIONS[pair[1]]),
                                 p_blue=float(p[0]), p_yellow=float(p[1])))
    return rows, ws
