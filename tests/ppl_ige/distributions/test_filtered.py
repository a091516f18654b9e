"""The EKF's filtered states (ppl_ige/distributions/filtered.py) against the online filter's own
predictions, which carry the covariance by another route (the Joseph form) after a lost frame."""

import numpy as np
import pytest
import torch

from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.distributions.filter import TrajectoryFilter
from ppl_ige.distributions.filtered import filtered_states

from .test_trajectory import NOISE, linear_plan, make_sensor, observations


@pytest.mark.parametrize("lost", [(), (2,), (1, 4)])
def test_filtered_means_and_covariances_predict_what_the_online_filter_predicts(lost):
    plan, sensor = linear_plan(T=6), make_sensor()
    y = observations(plan, sensor)
    y[list(lost)] = np.nan
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    means, covs = filtered_states(track, y)
    pre = track.precomputation
    deltas = means - pre.Xbar[: len(y)]
    online = TrajectoryFilter(track)
    for t, row in enumerate(y[:-1]):
        online.update(row)
        predicted_delta = (pre.F[t] @ deltas[t][..., None])[..., 0]
        torch.testing.assert_close(online.delta, predicted_delta, rtol=1e-9, atol=1e-10)
        if online.P is not None:                          # after a lost frame: the Joseph-form covariance
            predicted = pre.F[t] @ covs[t] @ pre.F[t].transpose(-1, -2) + pre.Q[t]
            torch.testing.assert_close(online.P, predicted, rtol=1e-8, atol=1e-10)
    assert covs.shape == (len(y), *track.plan_batch_shape, track.nx, track.nx)
    assert bool((torch.linalg.eigvalsh(covs) > 0).all())


def test_filtered_states_refuse_more_frames_than_the_plan():
    plan, sensor = linear_plan(T=3), make_sensor()
    y = np.zeros((6, sensor.dim))
    with pytest.raises(ValueError, match="more than"):
        filtered_states(TrajectoryLikelihood(plan, sensor, NOISE), y)
