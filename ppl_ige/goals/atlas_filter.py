"""Continuous goals at sensor speed: an atlas of plans, its filter tables, and an online SMC.

With a :class:`~ppl_ige.planning.plan_atlas.PlanAtlas` (plans on a grid of table points),
each node's EKF precomputation (:mod:`ppl_ige.distributions.precompute`: predicted
observations ``ȳ_t``, Jacobians ``H_t``, closed-loop dynamics ``F_t``, Kalman gains ``G_t``
and whitening factors ``L_t⁻¹``, all independent of the data) is tabled once per frame. A
target ``g`` anywhere in the atlas gets the bilinear blend of its cell's four rows::

    ŷ_t = ȳ_t(g) + H_t(g) δ̂_t,   z_t = L_t⁻¹(g) (y_t - ŷ_t),   δ̂_{t+1} = F_t(g) (δ̂_t + G_t(g) (y_t - ŷ_t)),
    log p(y_t | y_{0:t-1}, g) = -|z_t|²/2 + Σ log diag L_t⁻¹(g) - (m/2) log 2π

(a blend of lower-triangular factors with positive diagonals is one, so every frame's
predictive is a proper Gaussian and the product is a density over the recording). At the
nodes this is the EKF of the node's own plan exactly. A frame costs each particle one blend
of four table rows and a few small products, so thousands of particles run at sensor rate.

:class:`ContinuousGoalSMC` filters a target uniform over the atlas's rectangle: weights
updated frame by frame, systematic resampling when the effective sample size falls below a
threshold, then Metropolis-Hastings moves (Gaussian random walk scaled by the particles'
spread, reflected into the rectangle) scored on every frame so far (Chopin 2002's
resample-move). A move's cost grows with the frames so far, so the moves after a resampling
go in ``move_spread`` batches of particles (a random order drawn at the resampling), and a
batch's proposals are scored on at most ``move_budget`` frames per update, catching up with
the frames so far over the next updates before the accept step (both sides of the ratio are
then scored on all frames seen): no update's work grows with the length of the stream. A
lost frame recomputes the nodes' covariance path for the new pattern
(the frames before it keep theirs).
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch
from scipy import sparse

from ppl_ige.distributions import as_observations
from ppl_ige.distributions.precompute import Precomputation

__all__ = ["AtlasTables", "ContinuousGoalSMC", "atlas_log_likelihoods", "blend_matrix"]


class AtlasTables:
    """Per-frame EKF rows of every atlas node, packed for blending.

    :param atlas: the :class:`~ppl_ige.planning.plan_atlas.PlanAtlas`.
    :param sensor: the observation model; ``noise``: the motion noise the observer assumes.
    :param frames: frames tabled (at most the plans' T + 1).

    ``rows(t, seen)`` is (n_nodes, D) for frame t: ``ȳ`` (m), ``H`` (m x ndx), ``F`` (ndx x ndx;
    zeros at the last frame), ``G`` (ndx x m), ``L⁻¹`` (m x m), flattened in that order.
    """

    def __init__(self, atlas, sensor, noise, frames: int):
        plan = atlas.node_plan()
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float64)  # noqa: E731
        self.pre = Precomputation(t(plan.states), t(plan.A), t(plan.B), t(plan.gains), sensor, noise, frames)
        self.atlas, self.frames = atlas, int(frames)
        self.m, self.nx = self.pre.m, self.pre.nx
        self._packed = {}

    def rows(self, seen: np.ndarray) -> np.ndarray:
        """(frames, n_nodes, D) rows for the pattern of seen frames ``seen`` (len = frames so far);
        frames past it use the all-seen schedule."""
        pattern = np.ones(self.frames, bool)
        pattern[: len(seen)] = seen
        key = pattern.tobytes()
        if key not in self._packed:
            if len(self._packed) > 16:
                self._packed.clear()
            sched = self.pre.schedule(torch.as_tensor(pattern))
            n, N, nx = self.frames, self.atlas.n_nodes, self.nx
            F = np.zeros((n, N, nx, nx))
            F[:-1] = self.pre.F.numpy()
            parts = [self.pre.ybar.numpy(), self.pre.H.numpy(), F, sched.G.numpy(), sched.Linv.numpy()]
            self._packed[key] = np.concatenate([p.reshape(n, N, -1) for p in parts], -1)
        return self._packed[key]

    def unpack(self, r: np.ndarray):
        """``(ȳ, H, F, G, L⁻¹)`` from blended rows (N, D)."""
        m, nx = self.m, self.nx
        sizes = (m, m * nx, nx * nx, nx * m, m * m)
        out, at = [], 0
        for size, shape in zip(sizes, ((m,), (m, nx), (nx, nx), (nx, m), (m, m))):
            out.append(r[:, at : at + size].reshape(-1, *shape))
            at += size
        return out


def blend_matrix(atlas, xy):
    """The sparse (N, n_nodes) matrix of bilinear weights of targets ``xy`` (N, 2): row n holds
    target n's four corner weights, so ``W @ rows`` blends any per-node table."""
    idx, w = atlas.weights(xy)
    N = len(idx)
    return sparse.csr_matrix((w.ravel(), idx.ravel(), np.arange(0, 4 * N + 1, 4)), shape=(N, atlas.n_nodes))


def _frame_step(tables, rows_t, W, delta, y_t, seen_t):
    """One frame for N targets (their blend matrix ``W``): log-likelihoods of ``y_t``, next deviations."""
    ybar, H, F, G, Linv = tables.unpack(W @ rows_t)
    e = y_t - ybar - (H @ delta[..., None])[..., 0]
    if not seen_t:
        return np.zeros(len(delta)), (F @ delta[..., None])[..., 0]
    z = (Linv @ e[..., None])[..., 0]
    ll = (
        -0.5 * (z**2).sum(-1)
        + np.log(np.diagonal(Linv, axis1=-2, axis2=-1)).sum(-1)
        - 0.5 * tables.m * math.log(2 * math.pi)
    )
    delta = (F @ (delta + (G @ e[..., None])[..., 0])[..., None])[..., 0]
    return ll, delta


def atlas_log_likelihoods(tables: AtlasTables, observed, xy) -> np.ndarray:
    """Per-frame predictive log-likelihoods of the recording under each target ``xy`` (N, 2): (N, n)."""
    y, seen = as_observations(observed, tables.m)
    y, seen = y.numpy(), seen.numpy()
    W = blend_matrix(tables.atlas, xy)
    rows = tables.rows(seen)
    delta = np.zeros((W.shape[0], tables.nx))
    out = np.zeros((W.shape[0], len(y)))
    for t in range(len(y)):
        out[:, t], delta = _frame_step(tables, rows[t], W, delta, y[t], bool(seen[t]))
    return out


class ContinuousGoalSMC:
    """Online SMC over a target anywhere in an atlas's rectangle (module docstring).

    :param tables: the :class:`AtlasTables` of the atlas, the sensor and the noise.
    :param particles: N.
    :param seed: the random seed.
    :param ess_threshold: resample when the ESS falls below this fraction of N.
    :param moves: Metropolis-Hastings moves of each particle after each resampling.
    :param move_spread: the moves after a resampling go in this many batches of particles.
    :param move_budget: frames a batch's proposals are scored on per update (a batch catches up
        with the frames so far over several updates, so no update scores more than this).

    ``update(frame)`` takes one observed frame (m,) (NaN: lost) and returns :meth:`summary`.
    """

    def __init__(self, tables: AtlasTables, particles: int = 2000, seed: int = 0, ess_threshold: float = 0.5,
                 moves: int = 1, move_spread: int = 4, move_budget: int = 40):
        if particles < 2:
            raise ValueError(f"ContinuousGoalSMC: needs at least 2 particles, got {particles}")
        if not 0 < ess_threshold <= 1 or moves < 0 or move_spread < 1 or move_budget < 2:
            raise ValueError("ContinuousGoalSMC: ess_threshold in (0, 1], moves >= 0, move_spread >= 1, "
                             "move_budget >= 2")
        self.tables, self.N = tables, int(particles)
        self.rng = np.random.default_rng(seed)
        a = tables.atlas
        self.lo, self.hi = a.lo, a.hi
        self.xy = self.rng.uniform(self.lo, self.hi, (self.N, 2))
        self.logw = np.zeros(self.N)
        self.loglik = np.zeros(self.N)
        self.delta = np.zeros((self.N, tables.nx))
        self.ess_threshold, self.moves, self.move_spread = ess_threshold, int(moves), int(move_spread)
        self.move_budget = int(move_budget)
        self.pending = np.zeros(0, dtype=np.int64)
        self.job = None
        self.y, self.seen = [], []
        self.resamplings, self.accepted, self.proposed = 0, 0, 0
        self.W = blend_matrix(a, self.xy)

    @property
    def frame(self) -> int:
        """Frames filtered so far."""
        return len(self.y)

    def ess(self) -> float:
        w = np.exp(self.logw - self.logw.max())
        return float(w.sum() ** 2 / (w**2).sum())

    def update(self, frame) -> dict:
        """Filter one frame; :returns: :meth:`summary`."""
        y_t = np.asarray(frame, dtype=float).reshape(-1)
        if y_t.shape != (self.tables.m,):
            raise ValueError(f"ContinuousGoalSMC.update: a frame has {self.tables.m} values, got {y_t.shape}")
        seen_t = bool(np.isfinite(y_t).all())
        t = self.frame
        if t >= self.tables.frames:
            raise ValueError(f"ContinuousGoalSMC: the plans cover {self.tables.frames} frames")
        self.y.append(np.where(np.isfinite(y_t), y_t, 0.0))
        self.seen.append(seen_t)
        rows = self.tables.rows(np.asarray(self.seen))
        ll, self.delta = _frame_step(self.tables, rows[t], self.W, self.delta, self.y[-1], seen_t)
        self.logw += ll
        self.loglik += ll
        if self.ess() < self.ess_threshold * self.N:
            self._resample()
        if self.job is None and len(self.pending):
            share = -(-self.N * self.moves // self.move_spread)
            chosen, self.pending = self.pending[:share], self.pending[share:]
            self.job = self._propose(chosen)
        if self.job is not None:
            self._advance(rows)
        return self.summary()

    def _resample(self):
        """Systematic resampling; the particles' moves are queued (a random order, ``moves`` each)."""
        w = np.exp(self.logw - self.logw.max())
        w /= w.sum()
        u = (self.rng.random() + np.arange(self.N)) / self.N
        anc = np.minimum(np.searchsorted(np.cumsum(w), u), self.N - 1)
        self.xy, self.loglik, self.delta = self.xy[anc], self.loglik[anc], self.delta[anc]
        self.logw = np.zeros(self.N)
        self.resamplings += 1
        self.pending = np.concatenate([self.rng.permutation(self.N) for _ in range(self.moves)])
        self.job = None                                   # a move under way was for the old particles
        self.W = blend_matrix(self.tables.atlas, self.xy)

    def _propose(self, chosen) -> dict:
        """Proposals for the particles ``chosen`` (a Gaussian random walk scaled by the particles'
        spread, reflected into the rectangle: symmetric), to be scored by :meth:`_advance`."""
        scale = 2.38 / math.sqrt(2) * np.maximum(self.xy.std(0), 1e-4)
        prop = self.xy[chosen] + scale * self.rng.standard_normal((len(chosen), 2))
        prop = np.where(prop < self.lo, 2 * self.lo - prop, prop)
        prop = np.where(prop > self.hi, 2 * self.hi - prop, prop)
        prop = np.clip(prop, self.lo, self.hi)
        return {"chosen": chosen, "prop": prop, "W": blend_matrix(self.tables.atlas, prop),
                "delta": np.zeros((len(chosen), self.tables.nx)), "ll": np.zeros(len(chosen)), "scored": 0}

    def _advance(self, rows):
        """Score the move under way on at most ``move_budget`` more frames; once it has caught up
        with every frame so far, accept each proposal with ``min(1, p(y | g') / p(y | g))`` (uniform
        prior, symmetric proposal; both sides scored on all frames so far)."""
        job = self.job
        end = min(self.frame, job["scored"] + self.move_budget)
        for t in range(job["scored"], end):
            step, job["delta"] = _frame_step(self.tables, rows[t], job["W"], job["delta"], self.y[t],
                                             self.seen[t])
            job["ll"] += step
        job["scored"] = end
        if end < self.frame:
            return
        self.job = None
        chosen, prop, ll, delta = job["chosen"], job["prop"], job["ll"], job["delta"]
        accept = np.log(self.rng.random(len(chosen))) < ll - self.loglik[chosen]
        moved = chosen[accept]
        self.xy[moved], self.loglik[moved], self.delta[moved] = prop[accept], ll[accept], delta[accept]
        self.accepted += int(accept.sum())
        self.proposed += len(chosen)
        if len(moved):
            self.W = blend_matrix(self.tables.atlas, self.xy)

    def summary(self) -> dict:
        """``{"frame", "mean" (2,), "covariance" (2, 2), "ess"}`` of the current posterior over the
        target's table point."""
        w = np.exp(self.logw - self.logw.max())
        w /= w.sum()
        mean = w @ self.xy
        d = self.xy - mean
        return {
            "frame": self.frame - 1,
            "mean": mean,
            "covariance": (w[:, None] * d).T @ d,
            "ess": self.ess(),
        }

    def run(self, observed) -> list[dict]:
        """:meth:`update` over every row of ``observed``; the summaries, with ``seconds`` each."""
        out = []
        for row in np.asarray(observed, dtype=float):
            t0 = time.perf_counter()
            s = self.update(row)
            s["seconds"] = time.perf_counter() - t0
            out.append(s)
        return out
