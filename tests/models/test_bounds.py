"""Work is bounded before it starts, and parameters that would give meaningless results are
refused up front, with the limit and its reason (issue 16's regressions)."""

import json

import pytest

from ppl_ige.models.cli import main
from ppl_ige.models.common.scene_files import MAX_SCENE_FRAMES, checked_frames
from ppl_ige.models.reaching.scene import ReachingScene


def one_line_error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize("argv, message", [
    (["grid-game", "A", "--beta", "1e308"], "--beta: must be at most 10000"),
    (["grid-game", "A", "--rounds", "1000000"], "--rounds: must be at most 10000"),
    (["grid-game", "A", "--norm-bonus", "1e300"], "--norm-bonus: must be at most 10000"),
    (["sweep", "grid-game", "--games", "A", "--seeds", "0:1", "--beta", "1e9", "--out", "x.csv"],
     "--beta: must be at most 10000"),
    (["sweep", "grid-game", "--games", "A", "--seeds", "0:1", "--rounds", "99999", "--out", "x.csv"],
     "--rounds: must be at most 10000"),
])
def test_limits_of_the_grid_games(capsys, argv, message):
    assert message in one_line_error(capsys, argv)


@pytest.mark.parametrize("frames, message", [
    ("120", "frames: expected a whole number of frames 2..1000 (the timed model keeps about 0.4 MB a frame), "
            "got '120'"),
    (1000000, "frames: expected a whole number of frames 2..1000 (the timed model keeps about 0.4 MB a "
              "frame), "
              "got 1000000"),
    (119.5, "got 119.5"),
    (True, "got True"),
    (1, "frames: expected a whole number of frames 2..1000"),
    (1e400, "Infinity is not a JSON number"),
])
def test_scene_frames_are_checked_with_the_reason(capsys, tmp_path, frames, message):
    d = ReachingScene.default().to_dict()
    d["frames"] = frames
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(d))
    assert message in one_line_error(capsys, ["reach", "--scene", str(path)])


def test_overflowing_frames_and_the_largest_scene():
    with pytest.raises(ValueError, match="got inf"):
        checked_frames(float("1e400"))
    assert checked_frames(MAX_SCENE_FRAMES) == MAX_SCENE_FRAMES and checked_frames(120.0) == 120
