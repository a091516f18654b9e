"""The trajectory EKF run online: one frame at a time, as a reach is seen.

The model and its prediction-error decomposition are in :mod:`ppl_ige.distributions.trajectory`;
this filter gives the same per-frame terms ``log p(y_t | y_{0:t-1})`` as
``TrajectoryLikelihood.log_likelihoods`` without waiting for the whole reach.
"""

from __future__ import annotations

import torch

from .kalman import covariance_step
from .precompute import gaussian_log_density
from .sensors import DTYPE

__all__ = ["TrajectoryFilter"]


class TrajectoryFilter:
    """The filter run online: ``update(y)`` takes the next frame, returns its log-likelihood ``(*b,)``.

    Uses the likelihood's precomputed gains while no frame has been lost; after a lost
    frame it carries the covariance itself (:func:`~.kalman.covariance_step`, a few more batched
    products per frame).
    ``log_likelihood`` holds the running total ``(*b,)``, i.e. ``log p(y_{0:t} | plan)`` per goal.

    :param track: the ``TrajectoryLikelihood`` whose plan, sensor and noise it filters.
    """

    def __init__(self, track):
        self.track = track
        self.t = 0
        b = track.plan_batch_shape
        self.delta = track.precomputation.ybar.new_zeros(*b, track.nx)
        self.P = None
        self.log_likelihood = track.precomputation.ybar.new_zeros(b)

    def update(self, y) -> torch.Tensor:
        """Take frame t's observation.

        :param y: (m,) the observation (NaN: lost).
        :returns: ``log p(y_t | y_{0:t-1})`` per goal, ``(*b,)``; 0 for a lost frame.
        """
        tr, pre = self.track, self.track.precomputation
        if self.t >= tr.frames:
            raise ValueError(f"TrajectoryFilter: the plan has only {tr.frames} frames")
        y = torch.as_tensor(y, dtype=DTYPE).reshape(tr.m)
        seen = not bool(torch.isnan(y).any())
        t = self.t
        if tr.relinearize:
            P = pre.P0.clone() if self.P is None else self.P
            h, L, self.delta, self.P = tr.ekf_step(t, self.delta, P, y if seen else None)
            ll = torch.zeros_like(self.log_likelihood)
            if seen:
                z = torch.linalg.solve_triangular(L, (y - h)[..., None], upper=False)[..., 0]
                ll = gaussian_log_density(z, torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1), tr.m)
            return self._advance(ll)
        H = pre.H[t]
        yhat = pre.ybar[t] + (H @ self.delta[..., None])[..., 0]
        if self.P is None and seen:
            sched = pre.full
            e = y - yhat
            z = (sched.Linv[t] @ e[..., None])[..., 0]
            ll = gaussian_log_density(z, sched.logdet[t], tr.m)
            self.delta = self.delta + (sched.G[t] @ e[..., None])[..., 0]
        else:
            P = pre.full.P[t] if self.P is None else self.P
            predict = t + 1 < tr.frames
            step = covariance_step(P, H, pre.R, pre.F[t] if predict else None, pre.Q[t] if predict else None,
                                   seen)
            ll = torch.zeros_like(self.log_likelihood)
            if seen:
                e = y - yhat
                z = (step.Linv @ e[..., None])[..., 0]
                logdet = torch.log(torch.diagonal(step.L, dim1=-2, dim2=-1)).sum(-1)
                ll = gaussian_log_density(z, logdet, tr.m)
                self.delta = self.delta + (step.gain @ e[..., None])[..., 0]
            self.P = step.P_next if predict else step.P_filtered
        if t + 1 < tr.frames:
            self.delta = (pre.F[t] @ self.delta[..., None])[..., 0]
        return self._advance(ll)

    def _advance(self, ll: torch.Tensor) -> torch.Tensor:
        self.t += 1
        self.log_likelihood = self.log_likelihood + ll
        return ll
