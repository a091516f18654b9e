"""An observer's judgments of recorded grid-game matches (models/grid_games/observe.py and
``ppl-ige grid-game GAME --observe FILE``)."""

import json

import numpy as np
import pytest

from ppl_ige.models import grid_games as gg
from ppl_ige.models.cli import main
from ppl_ige.models.grid_games.observe import judgments, read_recorded_match
from ppl_ige.planning.markov_game import ACTIONS

N, S, E, W, STAY = range(5)


@pytest.fixture(scope="module")
def tables():
    """Games A and D's policy tables at the command's defaults (beta 4, k 1)."""
    return {name: gg.PolicyTables(gg.make_game(name), 4.0, 1) for name in "AD"}


def write(tmp_path, obj, name="match.json"):
    path = tmp_path / name
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return str(path)


def observe_json(capsys, game, path, *extra):
    assert main(["grid-game", game, "--observe", path, "--json", *extra]) == 0
    out = capsys.readouterr()
    assert out.err == ""
    return json.loads(out.out)


def has_contest(game, rnd):
    for s, (a0, a1) in zip(rnd.states, rnd.moves):
        cells = game.state_cells[s]
        if game.outcomes(cells[0], cells[1], a0, a1)[1][1] > 0:
            return True
    return False


def played(tables, seed, rounds=6):
    return gg.play_match("D", rounds=rounds, seed=seed, tables=tables["D"])


def recorded_beliefs(match):
    """(P(blue coop), P(yellow coop)) after every move, from the players' own beliefs."""
    return np.concatenate([r.p_trace[:, ::-1] for r in match.rounds])


def test_observing_a_played_match_gives_the_players_own_beliefs(tmp_path, capsys, tables):
    match = gg.play_match("D", rounds=6, seed=3, tables=tables["D"])
    out = observe_json(capsys, "D", write(tmp_path, match.to_json()))
    assert out["game"] == "D" and out["observed_rounds"] == 6
    got = out["judgments"]
    assert [(j["round"], j["move"]) for j in got] == [(r, t) for r, rnd in enumerate(match.rounds)
                                                      for t in range(len(rnd.moves))]
    assert [j["moves"] for j in got] == [m for r in match.rounds for m in r.to_json()["moves"]]
    np.testing.assert_allclose([j["p_cooperative"] for j in got], recorded_beliefs(match), atol=1e-12)
    np.testing.assert_allclose(out["w"], [r.w for r in match.rounds])
    # the text output has one line per move plus a summary per round
    assert main(["grid-game", "D", "--observe", write(tmp_path, match.to_json())]) == 0
    text = capsys.readouterr().out.splitlines()
    assert len(text) == 2 + len(got) + 2 + 6


def test_judgments_follow_the_file_not_the_game_played(tmp_path, capsys, tables):
    # a different match gives different judgments: the check above can fail
    a = gg.play_match("D", rounds=6, seed=3, tables=tables["D"])
    b = gg.play_match("D", rounds=6, seed=4, tables=tables["D"])
    out = observe_json(capsys, "D", write(tmp_path, b.to_json()))
    got = np.array([j["p_cooperative"] for j in out["judgments"]])
    assert got.shape != recorded_beliefs(a).shape or not np.allclose(got, recorded_beliefs(a))
    np.testing.assert_allclose(got, recorded_beliefs(b), atol=1e-12)


def test_states_can_be_left_out_when_no_move_was_a_contest(tmp_path, capsys, tables):
    game = tables["D"].game
    match = gg.play_match("D", rounds=6, seed=3, tables=tables["D"])
    assert not any(has_contest(game, r) for r in match.rounds)
    data = match.to_json()
    for r in data["rounds"]:
        del r["states"]
    recorded = read_recorded_match(write(tmp_path, data), "D")
    for (states, moves), rnd in zip(recorded.rounds, match.rounds):
        np.testing.assert_array_equal(states, rnd.states)
        np.testing.assert_array_equal(moves, rnd.moves)
    # action names in any case and as indices read the same
    for r in data["rounds"]:
        r["moves"] = [[b.lower(), ACTIONS.index(y)] for b, y in r["moves"]]
    out = observe_json(capsys, "D", write(tmp_path, data))
    np.testing.assert_allclose([j["p_cooperative"] for j in out["judgments"]], recorded_beliefs(match),
                               atol=1e-12)


def test_a_contest_without_states_is_an_error_naming_the_round_and_move(tmp_path, capsys, tables):
    game = tables["D"].game
    seed = next(s for s in range(50)
                if any(has_contest(game, r) for r in played(tables, s).rounds))
    match = gg.play_match("D", rounds=6, seed=seed, tables=tables["D"])
    r = next(i for i, rnd in enumerate(match.rounds) if has_contest(game, rnd))
    data = match.to_json()
    observe_json(capsys, "D", write(tmp_path, data))                   # with its states: fine
    del data["rounds"][r]["states"]
    assert main(["grid-game", "D", "--observe", write(tmp_path, data)]) == 2
    out = capsys.readouterr()
    err = out.err.strip().splitlines()
    assert len(err) == 1 and out.out == ""
    assert f"round {r}, move" in err[0] and "contest" in err[0] and '"states"' in err[0]
    # the smallest contest: both step into the centre of D at once
    assert main(["grid-game", "D", "--observe", write(tmp_path, {"rounds": [{"moves": [["E", "W"]]}]})]) == 2
    assert "round 0, move 0" in capsys.readouterr().err


BAD_FILES = {
    "not json": ("{rounds: [", "match.json is not valid JSON: Expecting property name"),
    "no rounds": ({"game": "A"}, "match.json: missing key 'rounds'"),
    "rounds not a list": ({"rounds": {"moves": []}},
                          "rounds: expected a list of 1..10000 rounds, got an object"),
    "round without moves": ({"rounds": [{"states": [55]}]}, "missing key 'moves' in rounds[0]"),
    "unknown action": ({"rounds": [{"moves": [["N", "up"]]}]},
                       "rounds[0].moves[0][1]: expected one of "
                       "['N', 'S', 'E', 'W', 'stay', 'n', 's', 'e', 'w'], "
                       "got 'up'"),
    "action out of range": ({"rounds": [{"moves": [[0, 5]]}]}, "rounds[0].moves[0][1]: expected an action"),
    "not a pair": ({"rounds": [{"moves": [["N"]]}]}, "pair"),
    "wrong game": ({"game": "D", "rounds": [{"moves": [["N", "stay"]]}]}, "game 'D'"),
    "moves after the end": ({"rounds": [{"moves": [["N", "stay"], ["N", "stay"], ["E", "stay"], ["E", "stay"],
                                                   ["stay", "stay"]]}]}, "after the round ended"),
    "states of the wrong length": ({"rounds": [{"moves": [["N", "stay"]], "states": [55, 37]}]}, '"states"'),
    "not a state": ({"rounds": [{"moves": [["N", "stay"]], "states": [72]}]}, "not a state"),
    "states not the moves'": ({"rounds": [{"moves": [["N", "stay"], ["N", "stay"]], "states": [55, 55]}]},
                              "cannot follow"),
}


@pytest.mark.parametrize("name", BAD_FILES)
def test_bad_files_exit_2_with_one_line(tmp_path, capsys, name):
    content, phrase = BAD_FILES[name]
    assert main(["grid-game", "A", "--observe", write(tmp_path, content), "--json"]) == 2
    out = capsys.readouterr()
    err = out.err.strip().splitlines()
    assert len(err) == 1 and out.out == "", out.err
    assert phrase in err[0]


def test_observe_rejects_rounds_and_a_missing_file(tmp_path, capsys):
    path = write(tmp_path, {"rounds": [{"moves": [["N", "stay"]]}]})
    assert main(["grid-game", "A", "--observe", path, "--rounds", "3"]) == 2
    assert main(["grid-game", "A", "--observe", str(tmp_path / "none.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--rounds" in err[0] and "none.json does not exist" in err[1]


def test_a_hand_checked_round_in_game_a(tmp_path, capsys, tables):
    """Blue walks N, N, E, E to its goal while yellow stays: by Bayes' rule on the tables."""
    tab = tables["A"]
    game = tab.game
    cell = {rc: i for i, rc in enumerate(game.grid.cells)}
    blue_path = [(2, 0), (1, 0), (0, 0), (0, 1)]                       # before each move; goal (0, 2)
    states = [game.state_index(cell[b], cell[(2, 2)]) for b in blue_path]
    moves = [(N, STAY), (N, STAY), (E, STAY), (E, STAY)]
    coop, comp = tab.cooperate(0.5), tab.compete                        # round 0 plans with w = 0.5
    expected = []
    like = np.ones((2, 2))                                              # [player, compete / cooperate]
    for s, pair in zip(states, moves):
        for j in (0, 1):
            like[j] *= comp[j][s, pair[j]], coop[j][s, pair[j]]
        post = 0.5 * like[:, 1] / (0.5 * like[:, 1] + 0.5 * like[:, 0])
        expected.append(post)
    data = {"game": "A", "rounds": [{"moves": [[ACTIONS[a] for a in m] for m in moves]}]}
    out = observe_json(capsys, "A", write(tmp_path, data))
    assert [j["moves"] for j in out["judgments"]] == [["N", "stay"], ["N", "stay"], ["E", "stay"],
                                                      ["E", "stay"]]
    np.testing.assert_allclose([j["p_cooperative"] for j in out["judgments"]], expected, rtol=1e-9)
    assert out["w"] == [0.5]
    # the same through the library, with the states given
    with_states = dict(data, rounds=[dict(data["rounds"][0], states=states)])
    recorded = read_recorded_match(write(tmp_path, with_states), "A")
    rows, ws = judgments(tab, recorded)
    np.testing.assert_allclose([(r.p_blue, r.p_yellow) for r in rows], expected, rtol=1e-9)
    # a lesioned observer's belief is a point mass
    out = observe_json(capsys, "A", write(tmp_path, data), "--lesion", "only-compete")
    assert all(j["p_cooperative"] == [0.0, 0.0] for j in out["judgments"])


def test_plot_writes_a_png(tmp_path, capsys, tables):
    match = gg.play_match("D", rounds=3, seed=3, tables=tables["D"])
    png = tmp_path / "judgments.png"
    assert main(["grid-game", "D", "--observe", write(tmp_path, match.to_json()), "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from ppl_ige.models.grid_games.observe_plots import plot_judgments

    recorded = read_recorded_match(write(tmp_path, match.to_json()), "D")
    rows, _ = judgments(tables["D"], recorded)
    one = tmp_path / "round1.png"
    plot_judgments(rows, path=str(one), round=1)
    assert one.stat().st_size > 1000
    with pytest.raises(ValueError, match="round 7"):
        plot_judgments(rows, round=7)
