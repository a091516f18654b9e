"""The online timed posterior against the whole-recording one: frame by frame the same numbers
(free and fixed timing, all seen and with lost frames, recordings longer than the scene and
than the tables), in per-frame work that does not grow with the frames read."""

import dataclasses

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige.goals.timing import (
    OnlineTimedPosterior,
    plan_timed,
    timed_observations,
    timed_posterior,
    timing_summary,
)
from ppl_ige.models.reaching.scene import ReachingScene

FRAMES = 200  # longer than the scene's 120 frames


@pytest.fixture(scope="module")
def scene():
    return ReachingScene.default()


@pytest.fixture(scope="module")
def timed(scene):
    with ige.handlers.cache():
        return plan_timed(scene, scene.timing_grid())


@pytest.fixture(scope="module")
def reach(scene, timed):
    """A reach to target 5 of the grid's third duration after 20 frames at rest."""
    return timed_observations(scene, timed, 5, 2, 20, FRAMES, seed=3)


def with_lost(y, frames=(0, 15, 40, 41, 90, 150)):
    y = y.copy()
    y[list(frames)] = np.nan
    y[60, 1] = np.nan  # one NaN cell loses the frame
    return y


@pytest.mark.parametrize("fixed", [False, True], ids=["free", "fixed"])
@pytest.mark.parametrize("lost", [False, True], ids=["all-seen", "lost"])
def test_online_equals_timed_posterior_frame_by_frame(scene, timed, reach, fixed, lost):
    y = with_lost(reach) if lost else reach
    # a fresh copy of the plans with tables of 130 steps: the later steps are computed as they come
    fresh = dataclasses.replace(timed)
    online = OnlineTimedPosterior(scene, fresh, fixed=fixed, frames=130)
    assert online.table_frames == 130
    got, evidence = [], []
    for row in y:
        p = online.update(row)
        assert p.dtype == np.float64 and p.shape == (16,)
        np.testing.assert_array_equal(p, online.posterior)
        got.append(p)
        evidence.append(online.log_evidence)
    assert online.frame == FRAMES and online.table_frames == 130 and fresh.table_builds == 1
    ref = timed_posterior(scene, y, timed, fixed=fixed)
    np.testing.assert_allclose(np.array(got), ref.goal.numpy(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(evidence, ref.log_evidence.numpy(), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(online.duration, ref.duration[-1].numpy(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(online.onset, ref.onset[-1].numpy(), rtol=0, atol=1e-9)
    summary = timing_summary(ref.duration[-1].numpy(), ref.onset[-1].numpy(), timed.grid,
                             model="fixed" if fixed else "free")
    mine = online.timing()
    assert mine["model"] == summary["model"]
    for key in ("duration_s", "onset_s"):
        np.testing.assert_allclose(mine[key]["mean"], summary[key]["mean"], atol=1e-9)
        assert mine[key]["interval"] == summary[key]["interval"]


def test_before_any_frame_the_posterior_is_the_prior(scene, timed):
    online = OnlineTimedPosterior(scene, timed)
    assert online.frame == 0 and online.log_evidence == 0.0
    goal_probs = np.asarray(scene.goal_probs, dtype=float)
    np.testing.assert_allclose(online.posterior, goal_probs / goal_probs.sum(), atol=1e-12)
    durations = np.asarray(timed.grid.duration_probs, dtype=float)  # (K, J) P(duration | goal)
    np.testing.assert_allclose(online.duration, durations.T @ online.posterior, atol=1e-12)
    assert online.timing()["model"] == "free"


def test_per_frame_work_does_not_grow_with_the_frames_read(scene, timed, reach):
    """The state is one filter per hypothesis (and the start hold's): its size and the filter
    steps of a frame are bounded by the hypotheses, at frame 5 as at frame 400."""
    grid = timed.grid
    n_hyp = timed.n_goals * grid.n_durations * grid.n_onsets
    hold = reach[-1] + 0.001 * np.random.default_rng(0).standard_normal((1300, 3))
    y = np.concatenate([reach, hold])  # 15 s: past the tables and past the end hold's convergence
    y[1400] = np.nan
    online = OnlineTimedPosterior(scene, dataclasses.replace(timed), frames=130)
    span = max(grid.onsets) - min(grid.onsets) + 1
    sizes, work, later = [], [], []
    for row in y:
        online.update(row)
        sizes.append(online.state_nbytes())
        work.append(online.work)
        later.append(online.steps_beyond_tables)
    assert len(set(sizes[:1400])) == 1 and len(set(sizes[1400:])) == 1  # own covariances from the lost frame
    assert max(work) <= n_hyp + 1
    assert set(work[max(grid.onsets):]) == {n_hyp}  # every onset has started: one step per hypothesis
    assert max(later) <= span + 1 and online.table_frames == 130  # the steps in use, not all of them
    assert online._frozen is not None  # the end hold's filter converged: no more steps computed
    assert np.all(np.isfinite(online.posterior)) and abs(online.posterior.sum() - 1) < 1e-12


def test_bad_frames(scene, timed):
    online = OnlineTimedPosterior(scene, timed)
    with pytest.raises(ValueError, match="3 values"):
        online.update([0.1, 0.2])
    with pytest.raises(ValueError, match="infinite"):
        online.update([0.1, np.inf, 0.2])
    assert online.frame == 0
