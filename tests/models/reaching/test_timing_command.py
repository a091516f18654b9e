"""``reach`` and ``park`` with the timed model: the "timing" field, recordings longer than the
scene, the lesion, and bad timing options."""

import json

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige.goals import settling_frame
from ppl_ige.goals.timing import plan_timed, timed_posterior
from ppl_ige.models import reaching as R
from ppl_ige.models.cli import main
from ppl_ige.models.reaching.minimum_jerk import minimum_jerk_reach

TIMING_KEYS = {"model", "duration_s", "onset_s", "arrival_s", "level", "grid"}


def run_json(capsys, command, *argv):
    status = main([command, *argv, "--json"])
    out = capsys.readouterr()
    assert status == 0, out.err
    return json.loads(out.out)


def fails(capsys, *argv):
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


def test_a_simulated_reach_reports_its_timing(capsys):
    out = run_json(capsys, "reach", "--target", "3,1", "--duration", "0.5", "--onset", "0.3", "--seed", "1")
    assert {
        "targets",
        "hand_start",
        "dt",
        "frames",
        "observed_frames",
        "true_target",
        "posterior",
        "timing_s",
    } <= set(out)
    t = out["timing"]
    assert set(t) == TIMING_KEYS and t["model"] == "free"
    simulated = min(t["grid"]["durations_s"], key=lambda d: abs(np.log(d / 0.5)))
    assert t["duration_s"]["interval"][0] <= simulated <= t["duration_s"]["interval"][1]
    assert t["onset_s"]["interval"][0] <= 0.3 <= t["onset_s"]["interval"][1]
    assert abs(t["duration_s"]["mean"] - simulated) < 0.005 and abs(t["onset_s"]["mean"] - 0.3) < 0.005
    post = np.array(out["posterior"])
    assert post.shape == (out["observed_frames"], 16) and post[-1].argmax() == 13


def test_a_long_recording_of_a_fast_reach_is_read_and_understood_sooner(capsys, tmp_path):
    scene = R.ReachingScene.default()
    y, arrival = minimum_jerk_reach(
        scene.hand_start(), scene.targets[10], 0.4, 0.3, 1.5, scene.body.dt, 0.008, seed=5
    )
    assert len(y) > scene.frames
    path = tmp_path / "fast.csv"
    path.write_text("x,y,z\n" + "\n".join(",".join(f"{v:.6f}" for v in row) for row in y) + "\n")
    free = run_json(capsys, "reach", "--observations", str(path))
    fixed = run_json(capsys, "reach", "--observations", str(path), "--timing", "fixed")
    assert fixed["timing"]["model"] == "fixed" and fixed["timing"]["onset_s"] == {
        "mean": 0.0,
        "interval": [0.0, 0.0],
    }
    with ige.handlers.cache():
        timed = plan_timed(scene, scene.timing_grid())
        expected = timed_posterior(scene, np.round(y, 6), timed).goal.numpy()
    np.testing.assert_allclose(free["posterior"], expected, atol=1e-8)
    settle = {}
    for name, out in (("free", free), ("fixed", fixed)):
        p = np.array(out["posterior"])
        assert p.shape == (len(y), 16) and p[-1].argmax() == 10
        settle[name] = np.flatnonzero(p.argmax(-1) != 10)[-1] + 1
    assert settle["free"] < settle["fixed"] and settle["fixed"] > arrival + 20  # the lesion lags the hand


def test_fast_reaches_that_start_between_onset_cells_are_read_before_the_hand_arrives():
    """Issue 26: a 0.35 s reach starting 50 ms in, between the old 100 ms onset cells, looked like a
    reach to a farther target until the hand arrived. With the scene's 20 ms onsets every one of 6
    targets settles before arrival; the old grid, same reaches, settles fewer than 4 of them
    (measured 1 of 6; benchmarks/results_timing.md section 0 for the sets and the choice)."""
    scene = R.ReachingScene.default()
    goals = (1, 4, 6, 9, 12, 14)
    settled = {}
    with ige.handlers.cache():
        for step in (2, 10):
            timed = plan_timed(scene, scene.timing_grid(onset_step=step))
            n = 0
            for g in goals:
                y, arrival = minimum_jerk_reach(scene.hand_start(), scene.targets[g], 0.35, 0.05, 0.5,
                                                scene.body.dt, 0.008, seed=200 + g)
                p = timed_posterior(scene, y, timed).goal.numpy()
                assert p[-1].argmax() == g
                n += int(settling_frame(p, g) < arrival)
            settled[step] = n
    assert scene.timing_grid().onsets[:3] == (0, 2, 4)
    assert settled[2] == len(goals) and settled[10] < 4, settled


def test_park_reports_the_duration_of_the_drive(capsys):
    out = run_json(capsys, "park", "--spot", "4", "--duration", "6", "--seed", "2")
    t = out["timing"]
    assert set(t) == TIMING_KEYS and t["grid"]["onsets_s"] == [0.0]
    simulated = min(t["grid"]["durations_s"], key=lambda d: abs(np.log(d / 6)))
    assert t["duration_s"]["interval"][0] <= simulated <= t["duration_s"]["interval"][1]
    assert np.array(out["posterior"])[-1].argmax() == 4
    lesion = run_json(capsys, "park", "--spot", "4", "--timing", "fixed", "--seed", "2")
    assert lesion["timing"]["model"] == "fixed"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["reach", "--duration", "-1"], "--duration must be a positive number"),
        (["reach", "--duration", "nan"], "--duration must be a positive number"),
        (["reach", "--onset", "-0.2"], "--onset must be a number of seconds >= 0"),
        (["reach", "--duration", "1.6", "--onset", "1.0"], "after the model's latest onset (0.6 s)"),
        (["reach", "--duration", "3"], "off the model's grid of durations (0.35-1.60 s)"),
        (["park", "--duration", "12"],
         "11.7 s of movement make a recording longer than the 8.9 s one may have"),
        (["reach", "--timing", "loose"], "invalid choice"),
        (["park", "--duration", "0"], "--duration must be a positive number"),
    ],
)
def test_bad_timing_options(capsys, argv, message):
    assert message in fails(capsys, *argv)


def test_timing_options_and_observations_exclude_each_other(capsys, tmp_path):
    path = tmp_path / "obs.csv"
    path.write_text("x,y,z\n0.1,0.2,0.8\n")
    assert "an observed reach has its own" in fails(
        capsys, "reach", "--observations", str(path), "--duration", "1"
    )
