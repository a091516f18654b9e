"""The timed goal posterior one frame at a time, for a control loop (docs/architecture.md, "Timing").

:func:`~.program.timed_posterior` scores a whole recording; :class:`OnlineTimedPosterior`
gives the same numbers frame by frame, keeping each hypothesis's filter state instead of the
frames. Hypothesis ``h = (goal k, duration index j, onset o)`` reads absolute frame t as

    t < o:   the start hold, whose filter (δ̂, P) every hypothesis not yet started shares;
    t >= o:  plan step ``s = t - o`` of (k, j) (the plan, then the hold at its end),

and the running log joint ``ℓ_h(t) = log P(k) + log P(j | k) + log P(o) + Σ_{u<=t} log p(y_u | y_{0:u-1}, h)``
gives ``P(goal | y_{0:t}) = Σ_{j,o} exp(ℓ_h(t) - log p(y_{0:t}))``,
``log p(y_{0:t}) = logsumexp_h ℓ_h(t)``.

A frame costs O(hypotheses), whatever t is:

* every frame so far seen: the covariances are the tables' (:mod:`.tables`, a function of the
  plan step alone), so the state is the mean ``δ̂_{s|s-1}`` per hypothesis, (O, K, J, ndx), and
  a frame is one batched product ``[δ̂, y - ȳ_s] @ Mt_s = [z, δ̂_{s+1|s}]`` with
  ``log p(y | ...) = -½|z|² - Σ log diag L_s - ½ m log 2π``;
* from the first lost frame on, every hypothesis (and the start hold) carries its own
  covariance, (O, K, J, ndx, ndx), taken from the predicted-covariance table at its step, and
  a frame is one batched :func:`~.likelihood.kalman_step` (a lost frame predicts, and scores 0).

Steps beyond the tables' length are computed as they come, one step of the tables' recursion a
frame (keeping only the steps still in use), until a step has converged to the end hold's fixed
point (its fused matrices equal the step before's to round-off), which then serves every later
step: a stream may run for as long as it lasts, in bounded memory.
"""

from __future__ import annotations

import numpy as np

from .likelihood import kalman_step
from .program import timing_summary
from .tables import TimedTables

__all__ = ["OnlineTimedPosterior"]

_CONVERGED = 1e-14
"""Relative change of a table's last step below which it is the end hold's fixed point."""


def _logsumexp(a) -> float:
    top = np.max(a)
    if not np.isfinite(top):
        return float(top)
    return float(top + np.log(np.exp(a - top).sum()))


class OnlineTimedPosterior:
    """``P(goal | y_{0:t})`` of the timed model (or its fixed-timing lesion) updated one frame
    at a time (module docstring); equal to :func:`~.program.timed_posterior` on the same frames.

    :param scene: the :class:`~ppl_ige.protocols.GoalScene` (goal prior, sensor, motion noise).
    :param timed: its :class:`~.plans.TimedPlans` (:func:`~.plans.plan_timed`).
    :param fixed: the :func:`~.program.fixed_timing` lesion: only onset 0 and the scene's own
        duration are tracked (the others have probability 0).
    :param frames: plan steps to table at first (default the scene's frames); more are built
        when a recording outlasts them.

    Attributes: ``posterior`` (K,) float64 the current goal posterior (the prior before any
    frame); ``frame`` the frames read; ``log_evidence`` ``log p(y_{0:t})`` (0 before any frame);
    ``work`` the filter steps (hypotheses, plus one for the shared start hold) of the last update.
    """

    def __init__(self, scene, timed, fixed: bool = False, frames: int | None = None):
        grid = timed.grid
        self.scene, self.timed, self.fixed = scene, timed, bool(fixed)
        self.sensor, self.noise = scene.sensor, scene.motion_noise
        K, J, O = timed.n_goals, grid.n_durations, grid.n_onsets
        self.n_goals, self.n_durations, self.n_onsets = K, J, O
        if fixed:
            self._js = np.array([grid.fixed_index])
            self._os = np.array([grid.onsets.index(0)])
        else:
            self._js, self._os = np.arange(J), np.arange(O)
        self._onsets = np.asarray(grid.onsets, dtype=int)[self._os]  # (O',), ascending
        self._D = np.asarray(grid.durations, dtype=int)[self._js]  # (J',)
        log_goal = np.log(np.asarray(scene.goal_probs, dtype=np.float64))
        prior = log_goal[:, None, None]
        if not fixed:
            durations, onsets = grid.duration_log_probs().numpy(), grid.onset_log_probs().numpy()
            prior = prior + durations[:, :, None] + onsets[None, None]
        else:
            prior = np.broadcast_to(prior, (K, 1, 1))
        self._log_joint = np.array(prior.transpose(2, 0, 1), dtype=np.float64, order="C")  # (O', K, J')
        self._log_prior_evidence = _logsumexp(self._log_joint)
        self._build(int(frames) if frames is not None else int(scene.frames))
        src = self._src
        self.m, self.ndx = src.m, src.ndx
        Op, Jp = len(self._os), len(self._js)
        self._delta = np.zeros((Op, K, Jp, self.ndx))  # δ̂_{s|s-1} of every hypothesis
        self._P = None  # (O', K, J', ndx, ndx) once a frame was lost
        self._rest_delta = np.zeros(self.ndx)  # the start hold's δ̂_{t|t-1}
        self._rest_P = None
        self.frame = 0
        self.log_evidence = 0.0
        self.work = 0
        self._posterior_cache = None

    # -- tables ---------------------------------------------------------------------------

    def _build(self, frames: int) -> None:
        """The tables of ``frames`` plan steps (:meth:`~.plans.TimedPlans.tables`, shared with
        :func:`~.program.timed_posterior`) for the tracked durations, per step first: ``_Mt``
        (S, K, J', ndx + m, m + ndx), ``_ybar`` (S, K, J', m), ``_logdet`` (S, K, J'); and the
        predicted covariances ``_Ptab`` (S, K, J', ndx, ndx) of the same recursion (for the
        switch to own covariances at the first lost frame)."""
        tables = self.timed.tables(self.sensor, self.noise, frames)
        js = self._js
        full = len(js) == self.timed.grid.n_durations
        pick = (slice(None), slice(None), slice(None) if full else js)
        self._tables = tables
        self._src = src = tables.source
        self._Mt = tables.Mt_by_step[pick]
        self._ybar = tables.ybar_by_step[pick]
        self._logdet = np.ascontiguousarray(tables.logdet.transpose(2, 0, 1)[pick])
        S, K, nd = tables.frames, self.timed.n_goals, src.ndx
        Ptab = np.empty((S, K, len(js), nd, nd))
        P = np.broadcast_to(src.P0, (len(js), K, nd, nd)).copy()
        for jj, j in enumerate(js):
            for s in range(S):
                Ptab[s, :, jj] = P[jj]
                _, H, F, Q = src.step(int(j), s)
                _, _, P[jj] = TimedTables._fused(P[jj], H, F, Q, src.R)
        self._Ptab, self._P_next, self._S = Ptab, P, S
        self._later = {}  # plan step >= S -> (Mt, ybar, logdet, P) of (K, J'), the steps in use
        self._next_step = S  # the next step :meth:`_extend` computes
        self._frozen = None  # the step whose entries every later step reuses, once converged
        self._step_arrays()
        self.table_frames = S

    def _step_arrays(self) -> None:
        """Per tracked duration, the plan's ``(ȳ, H, F, Q)`` with the end hold appended as step
        D: (K, D + 1, ...), for the filter with its own covariances."""
        src = self._src
        self._steps_y, self._steps_H, self._steps_F, self._steps_Q = [], [], [], []
        for j in self._js:
            j = int(j)
            y, H = src.plan_obs[j]
            self._steps_y.append(np.concatenate([y, src.hold_y[:, j, None]], 1))
            self._steps_H.append(np.concatenate([H, src.hold_H[:, j, None]], 1))
            self._steps_F.append(np.concatenate([src.plan_F[j], src.hold_F[:, j, None]], 1))
            self._steps_Q.append(np.concatenate([src.plan_Q[j], src.hold_Q[:, j, None]], 1))

    def _extend(self, need: int, oldest: int) -> None:
        """Steps past the tables, one at a time, by the tables' own recursion (the same numbers
        a longer table would hold): one step of every (k, j) a frame, so O(hypotheses). Only
        steps >= ``oldest`` (still in use) are kept; once a step's fused matrices equal the
        step before's to round-off (:data:`_CONVERGED`: the end hold's filter has reached its
        fixed point, about 10 s into the reaching scene's hold) it serves every later step."""
        src, K, Jp = self._src, self.timed.n_goals, len(self._js)
        m, nd = self.m, self.ndx
        while self._frozen is None and self._next_step <= need:
            s = self._next_step
            Mt, yb = np.empty((K, Jp, nd + m, m + nd)), np.empty((K, Jp, m))
            ld = np.empty((K, Jp))
            P = np.ascontiguousarray(self._P_next.swapaxes(0, 1))  # P_{s|s-1} (K, J', ndx, ndx)
            for jj, j in enumerate(self._js):
                y, H, F, Q = src.step(int(j), s)
                Mt[:, jj], L, self._P_next[jj] = TimedTables._fused(self._P_next[jj], H, F, Q, src.R)
                yb[:, jj], ld[:, jj] = y, np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(-1)
            prev = self._entry(s - 1)
            self._later[s] = (Mt, yb, ld, P)
            self._next_step = s + 1
            if s > int(self._D.max()) and np.array_equal(yb, prev[1]) and (
                    np.abs(Mt - prev[0]).max() <= _CONVERGED * np.abs(Mt).max()):
                self._frozen = s
        for s in [s for s in self._later if s < oldest and s != self._frozen]:
            del self._later[s]

    def _entry(self, s: int):
        """``(Mt, ȳ, log det, P)`` of plan step s, each (K, J', ...)."""
        if s < self._S:
            return self._Mt[s], self._ybar[s], self._logdet[s], self._Ptab[s]
        return self._later[s if self._frozen is None else min(s, self._frozen)]

    def _at(self, s):
        """The fused tables at plan steps ``s`` (n,): ``(Mt, ȳ, log det, P)``, (n, K, J', ...)."""
        if len(s) and int(s.max()) >= self._S:
            self._extend(int(s.max()), int(s.min()))
            return tuple(np.stack(parts) for parts in zip(*(self._entry(int(v)) for v in s)))
        return self._Mt[s], self._ybar[s], self._logdet[s], self._Ptab[s]

    @property
    def steps_beyond_tables(self) -> int:
        """Steps past the tables held now (at most the onsets' span, plus a converged one)."""
        return len(self._later)

    def _gather(self, s):
        """``(ȳ, H, F, Q)`` at plan steps ``s`` (n,) of every goal and tracked duration:
        (n, K, J', m), (n, K, J', m, ndx), (n, K, J', ndx, ndx) twice."""
        out = []
        for arrays in (self._steps_y, self._steps_H, self._steps_F, self._steps_Q):
            out.append(np.stack([a[:, np.minimum(s, D)] for a, D in zip(arrays, self._D)], 2).swapaxes(0, 1))
        return out

    # -- the filter -----------------------------------------------------------------------

    def update(self, frame) -> np.ndarray:
        """Read frame t (the next one) and return ``P(goal | y_{0:t})``.

        :param frame: (m,) the observation; a row with any NaN is a lost frame.
        :returns: (K,) float64.
        :raises ValueError: a frame of the wrong size or with an infinite value.
        """
        y = np.asarray(frame, dtype=np.float64).reshape(-1)
        if y.shape[0] != self.m:
            raise ValueError(f"OnlineTimedPosterior.update: a frame has {self.m} values, got {y.shape[0]}")
        if np.isinf(y).any():
            raise ValueError("OnlineTimedPosterior.update: infinite values (use NaN for a lost frame)")
        seen = not np.isnan(y).any()
        if not seen:
            y = np.zeros(self.m)
            if self._P is None:
                self._own_covariances()
        t, m, nd, src = self.frame, self.m, self.ndx, self._src
        steps = t - self._onsets
        started = np.flatnonzero(steps >= 0)
        waiting = np.flatnonzero(steps < 0)
        new = np.flatnonzero(steps == 0)
        if len(new):  # these onsets leave the start hold now, with its filter
            self._delta[new] = self._rest_delta
            if self._P is not None:
                self._P[new] = self._rest_P
        if len(started):
            if self._P is None:  # the tables' covariances
                Mt, ybar, logdet, _ = self._at(steps[started])
                V = np.empty((len(started), self.n_goals, len(self._js), nd + m))
                V[..., :nd] = self._delta[started]
                np.subtract(y, ybar, out=V[..., nd:])
                out = (V[..., None, :] @ Mt)[..., 0, :]
                z = out[..., :m]
                ll = -0.5 * (z**2).sum(-1) - logdet - self._tables.log_norm
                self._delta[started] = out[..., m:]
            else:
                yb, H, F, Q = self._gather(steps[started])
                d, P = self._delta[started], self._P[started]
                _, _, ll, d, P = kalman_step(d, P, yb, H, F, Q, src.R, y, seen)
                self._delta[started], self._P[started] = d, P
            self._log_joint[started] += ll
        if len(waiting):  # the start hold, shared by every onset still to come
            if self._P is None:
                v = np.concatenate([self._rest_delta, y - self._tables.rest_y])
                out = v @ self._tables.rest_Mt
                z = out[:m]
                rest_ll = -0.5 * (z @ z) - self._tables.rest_logdet - self._tables.log_norm
                self._rest_delta = out[m:]
            else:
                hold = (src.rest_y, src.rest_H, src.rest_F, src.rest_Q, src.R)
                _, _, rest_ll, self._rest_delta, self._rest_P = kalman_step(
                    self._rest_delta, self._rest_P, *hold, y, seen)
            self._log_joint[waiting] += rest_ll
        self.work = len(started) * self.n_goals * len(self._js) + (1 if len(waiting) else 0)
        self.frame = t + 1
        self.log_evidence = _logsumexp(self._log_joint)
        self._posterior_cache = None
        return self.posterior

    def _own_covariances(self) -> None:
        """From the first lost frame on: every hypothesis's covariance from the table at its
        step (those not started get the start hold's when they start), the start hold's ``P_∞``."""
        steps = self.frame - self._onsets
        P = np.broadcast_to(self._src.P0, self._delta.shape + (self.ndx,)).copy()
        started = np.flatnonzero(steps >= 0)
        if len(started):
            P[started] = self._at(steps[started])[3]
        self._P = P
        self._rest_P = self._src.P0.copy()

    # -- read-outs ------------------------------------------------------------------------

    def _joint(self) -> np.ndarray:
        """(O', K, J') ``P(onset, goal, duration | y_{0:t})`` of the tracked hypotheses."""
        if self._posterior_cache is None:
            ev = self.log_evidence if self.frame else self._log_prior_evidence
            self._posterior_cache = np.exp(self._log_joint - ev)
        return self._posterior_cache

    @property
    def posterior(self) -> np.ndarray:
        """(K,) ``P(goal | y_{0:t})``, the prior before any frame."""
        return self._joint().sum((0, 2))

    @property
    def duration(self) -> np.ndarray:
        """(J,) ``P(duration index | y_{0:t})`` (one-hot at the scene's own for the lesion)."""
        out = np.zeros(self.n_durations)
        out[self._js] = self._joint().sum((0, 1))
        return out

    @property
    def onset(self) -> np.ndarray:
        """(O,) ``P(onset index | y_{0:t})`` (one-hot at onset 0 for the lesion)."""
        out = np.zeros(self.n_onsets)
        out[self._os] = self._joint().sum((1, 2))
        return out

    def timing(self, level: float = 0.9) -> dict:
        """:func:`~.program.timing_summary` of the current duration and onset posterior."""
        return timing_summary(self.duration, self.onset, self.timed.grid, level,
                              model="fixed" if self.fixed else "free")

    def state_nbytes(self) -> int:
        """Bytes of the per-hypothesis filter state (constant in t; larger once a frame was lost)."""
        arrays = [self._delta, self._log_joint, self._rest_delta]
        if self._P is not None:
            arrays += [self._P, self._rest_P]
        return int(sum(a.nbytes for a in arrays))
