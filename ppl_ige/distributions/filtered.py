"""The trajectory EKF's filtered states: where the observed body is, frame by frame.

:class:`~ppl_ige.distributions.TrajectoryLikelihood` scores observations; the same pass over
the plan's closed loop (:mod:`.precompute`) also estimates the state. With the predicted
deviation ``δ̂_{t|t-1}``, its covariance ``P_{t|t-1}`` and the gain ``G_t`` of the
precomputed schedule, the measurement update gives

    δ̂_{t|t} = δ̂_{t|t-1} + G_t (y_t - ȳ_t - H_t δ̂_{t|t-1}),     P_{t|t} = P_{t|t-1} - G_t H_t P_{t|t-1},

(no update on a lost frame) and the filtered state is ``x̂_{t|t} = x̄_t ⊕ δ̂_{t|t}``.
"""

from __future__ import annotations

import numpy as np
import torch

from ..linalg import symmetrized
from .sensors import DTYPE, as_observations

__all__ = ["filtered_states"]


def filtered_states(track, observed) -> tuple[torch.Tensor, torch.Tensor]:
    """The filtered state means and covariances of the observed frames under each plan.

    Only the precomputed filter (``relinearize=False``) is supported.

    :param track: a :class:`~ppl_ige.distributions.TrajectoryLikelihood`.
    :param observed: k <= ``track.frames`` rows (k, m) or (k, n_sites, 3); NaN rows are lost.
    :returns: ``x̂_{t|t}`` ``(k, *b, nx)`` and ``P_{t|t}`` ``(k, *b, ndx, ndx)`` for t = 0 .. k-1.
    """
    if track.relinearize:
        raise ValueError("filtered_states: only the precomputed filter (relinearize=False)")
    y, seen = as_observations(observed, track.m)
    k, pre = y.shape[0], track.precomputation
    if k > track.frames:
        raise ValueError(f"filtered_states: {k} frames, more than the plan's {track.frames}")
    sched = pre.schedule(seen)
    ybar, H, F, G = pre.ybar.numpy(), pre._np["H"], pre._np["F"], sched.G.numpy()
    delta = np.zeros((*pre.batch_shape, track.nx))
    deltas = np.empty((k, *pre.batch_shape, track.nx))
    for t in range(k):
        if bool(seen[t]):
            e = y[t].numpy() - ybar[t] - (H[t] @ delta[..., None])[..., 0]
            delta = delta + (G[t] @ e[..., None])[..., 0]
        deltas[t] = delta
        if t + 1 < k:
            delta = (F[t] @ delta[..., None])[..., 0]
    P = sched.P[:k]
    P_filtered = symmetrized(P - sched.G[:k] @ pre.H[:k] @ P)
    deltas = torch.as_tensor(deltas, dtype=DTYPE)
    displaced = getattr(track.sensor, "displaced", None)
    Xbar = pre.Xbar[:k]
    means = Xbar + deltas if displaced is None else displaced(Xbar, deltas)
    return means, P_filtered
