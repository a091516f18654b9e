"""The EKF's observation-independent precomputation: memoized by content in a caller's store,
and no change to torch's thread count."""

import numpy as np
import pytest
import torch

from ppl_ige.distributions import LinearSensor, MotionNoise, TrajectoryLikelihood, precomputation_key
from ppl_ige.handlers import cache
from ppl_ige.threads import torch_threads

from .test_trajectory import NOISE, linear_plan, make_sensor, observations


def test_equal_plans_built_separately_share_one_precomputation():
    store = {}
    a = TrajectoryLikelihood(linear_plan(seed=0), make_sensor(), NOISE, store=store)
    b = TrajectoryLikelihood(linear_plan(seed=0), make_sensor(), NOISE, store=store)   # equal, new objects
    assert len(store) == 1
    assert a.precomputation is b.precomputation
    y = observations(linear_plan(seed=0), make_sensor())
    fresh = TrajectoryLikelihood(linear_plan(seed=0), make_sensor(), NOISE)
    torch.testing.assert_close(a.log_prob(y), fresh.log_prob(y), rtol=0, atol=0)


@pytest.mark.parametrize("change", ["states", "A", "B", "gains", "sensor", "noise", "frames"])
def test_a_changed_plan_sensor_noise_or_frames_gets_its_own_precomputation(change):
    store = {}
    plan, sensor, noise, frames = linear_plan(seed=0), make_sensor(), NOISE, None
    first = TrajectoryLikelihood(plan, sensor, noise, store=store)
    plan = linear_plan(seed=0)
    if change in ("states", "A", "B", "gains"):
        getattr(plan, change)[(0,) * getattr(plan, change).ndim] += 1e-9      # one entry, barely
    elif change == "sensor":
        sensor = LinearSensor(sensor.C, sensor.d + 1e-9, sensor.covariance)
    elif change == "noise":
        noise = MotionNoise(control_std=NOISE.control_std, state_std=0.05 + 1e-9, initial_std=0.2)
    else:
        frames = 5
    second = TrajectoryLikelihood(plan, sensor, noise, frames=frames, store=store)
    assert len(store) == 2
    assert second.precomputation is not first.precomputation


def test_no_store_keeps_nothing_and_the_cache_handlers_store_serves():
    plan, sensor = linear_plan(seed=0), make_sensor()
    assert (TrajectoryLikelihood(plan, sensor, NOISE).precomputation
            is not TrajectoryLikelihood(plan, sensor, NOISE).precomputation)
    with cache() as c:
        a = TrajectoryLikelihood(plan, sensor, NOISE, store=c.store)
        b = TrajectoryLikelihood(linear_plan(seed=0), sensor, NOISE, store=c.store)
    assert a.precomputation is b.precomputation
    assert list(c.store) == [precomputation_key(*(torch.as_tensor(getattr(plan, k))
                                                  for k in ("states", "A", "B", "gains")), sensor, NOISE, 7)]


def test_the_library_leaves_torch_threads_alone(monkeypatch):
    plan, sensor = linear_plan(seed=0), make_sensor()
    y = observations(plan, sensor)
    y[2] = np.nan
    with torch_threads(2):
        def refuse(n):
            raise AssertionError(f"the library called torch.set_num_threads({n})")

        monkeypatch.setattr(torch, "set_num_threads", refuse)
        for relinearize in (False, True):
            track = TrajectoryLikelihood(plan, sensor, NOISE, relinearize=relinearize)
            track.log_prob(y)
            track.steps(y)
            track.sample((2,))
            f = track.filter()
            for row in y:
                f.update(row)
            assert torch.get_num_threads() == 2
        monkeypatch.undo()
