"""Iterative LQG (Todorov & Li 2005; Tassa, Erez & Todorov 2012), batched over goals.

Each iteration, for every goal still improving:

1. derivatives: ``A_t, B_t`` by ``mujoco.mjd_transitionFD`` on a thread pool, every
   ``derivative_skip`` steps and interpolated in between (MuJoCo MPC); cost derivatives
   from the task (Gauss-Newton);
2. backward pass, vectorized over goals with batched numpy linear algebra
   (:func:`~ppl_ige.planning.backward.backward_pass`): ``Q_x = l_x + A^T V_x``, ``Q_u = l_u + B^T V_x``,
   ``Q_xx = l_xx + A^T V_xx A``, ``Q_uu = l_uu + B^T V_xx B``, ``Q_ux = l_ux + B^T V_xx A``;
   ``k = -(Q_uu + \\lambda I)^{-1} Q_u``, ``K = -(Q_uu + \\lambda I)^{-1} Q_ux``;
   ``V_x = Q_x + K^T Q_uu k + K^T Q_u + Q_ux^T k``,
   ``V_xx = Q_xx + K^T Q_uu K + K^T Q_ux + Q_ux^T K`` (Tassa, Erez & Todorov 2012);
   with ``control_limits="box"`` the step and gains solve a box-constrained QP instead, so
   a step never leaves the actuators' ranges and a saturated control gets no feedback
   (control-limited DDP, Tassa, Mansard & Todorov 2014; :mod:`.box_qp`);
3. line search over ``alpha`` in ``10^linspace(0, -3, 11)``, largest first: closed-loop
   forward passes ``u_t = U_t + alpha k_t + K_t (x_t - X_t)`` stepped with ``mujoco.batch``
   (every goal still searching in one call per frame), a step accepted when the actual
   over the expected reduction ``-alpha (dV_1 + alpha dV_2)`` exceeds ``z_min``;
4. Levenberg-Marquardt schedule (Tassa's iLQG.m): on success
   ``d = min(d / f, 1 / f)``, ``lambda *= d`` (0 below ``lambda_min``); on failure
   ``d = max(d f, f)``, ``lambda = max(lambda d, lambda_min)``; give up above
   ``lambda_max``. Stop when an accepted reduction is below ``tol_fun`` or when
   ``mean_t max_i |k_ti| / (|u_ti| + 1) < tol_grad`` with ``lambda < 1e-5``.

5. reaching means reaching: a task with a ``tolerance`` (``ReachTask``: 1 cm) has its
   goals checked after convergence; a goal whose final error exceeds it has its final-state
   weights multiplied by ``reinforcement_factor`` (``task.reinforced``) and is planned again
   from its own controls, up to ``max_reinforcements`` times (a penalty method on the
   terminal constraint ``|p(x_T) - g| <= tol``). Goals the task reports out of reach
   (``task.out_of_reach``, bounded inverse kinematics) are not pushed: they are flagged
   ``out_of_reach`` with the distance, and ``reached`` is False. The plan's ``converged`` is
   True only for goals that converged *and* were reached, and a RuntimeWarning names every
   goal that was not, with its error.

After convergence the dynamics are linearized once more around the final nominal and a
last backward pass (``lambda = 0``) gives the feedback gains, so ``A``, ``B`` and ``K`` in
the :class:`~ppl_ige.planning.plan.Plan` describe the same trajectory (what an EKF over the
closed loop needs).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..protocols import BodyLike, TrajectoryTask, require
from .backward import backward_pass
from .plan import Plan, warn_unfinished_goals

__all__ = ["ILQG", "Plan", "backward_pass"]


def _as_plan_controls(warm, batch, T, nu):
    U = np.asarray(warm.controls if isinstance(warm, Plan) else warm, dtype=float)
    if U.shape[-2:] != (T, nu):
        raise ValueError(f"warm_start controls must end in (T={T}, nu={nu}), got {U.shape}")
    return np.broadcast_to(U, (*batch, T, nu)).reshape(-1, T, nu).copy()


@dataclass(frozen=True)
class ILQG:
    """iLQG planner: ``ILQG(...)(body, task, start=None, warm_start=None, horizon=None) -> Plan``.

    Defaults after Tassa's iLQG.m (Tassa, Erez & Todorov 2012).

    :param max_iterations: at most this many iterations per goal.
    :param tol_fun: stop when an accepted cost reduction is below this.
    :param tol_grad: stop when the relative feed-forward step is below this (with lambda < 1e-5).
    :param lambda_init: initial Levenberg-Marquardt parameter.
    :param lambda_factor: its growth factor ``f``.
    :param lambda_min: below this lambda is set to 0.
    :param lambda_max: give a goal up above this.
    :param alphas: line-search step sizes, largest first.
    :param z_min: minimum ratio of actual to expected reduction.
    :param derivative_skip: compute A, B every k steps during the iterations, interpolate in between.
    :param final_derivative_skip: the same for the plan's A, B (around the final nominal), which an
        EKF uses: every 4 steps keeps them within ~1% of every-step derivatives.
    :param threads: finite-difference threads (default: the body's).
    :param warm_start: ``"neighbour"`` (default): with several goals, plan the goal nearest their
        centroid first, then start every other goal from the controls of the nearest planned
        goal; ``"none"``: every goal from controls that hold the start still.
    :param regularization: ``"control"`` (``Q_uu + lambda I``, default) or ``"state"``
        (``V_xx + lambda I``).
    :param fd_eps: finite-difference step.
    :param control_limits: ``"clip"`` (default): the unconstrained step, controls clipped to
        the actuators' ranges in the rollouts; ``"box"``: steps and gains respect the ranges
        through a box-constrained QP in the backward pass (control-limited DDP, Tassa,
        Mansard & Todorov 2014), so a saturated control gets no feedback gain. Measured here:
        "box" finds the exact bounded optimum of a saturating linear problem (as "clip" did),
        took 85 against 66 iterations for the built-in arm's 16 targets, and was no faster on
        gymnasium's pusher over 1 s; hence not the default.
    :param reinforcement_factor: how much a goal's final-state weight grows each time it ends
        outside the task's tolerance.
    :param max_reinforcements: at most this many re-plans per goal (factor 10 and 4 rounds:
        up to 10^4 times the task's weight).
    :param warn: warn about goals that were not reached or did not converge.
    """

    max_iterations: int = 100
    tol_fun: float = 1e-4
    tol_grad: float = 1e-4
    lambda_init: float = 1.0
    lambda_factor: float = 1.6
    lambda_min: float = 1e-6
    lambda_max: float = 1e10
    alphas: tuple = tuple(float(a) for a in 10.0 ** np.linspace(0, -3, 11))
    z_min: float = 0.0
    derivative_skip: int = 8
    final_derivative_skip: int = 4
    threads: int | None = None
    warm_start: str = "neighbour"
    regularization: str = "control"
    fd_eps: float = 1e-6
    control_limits: str = "clip"
    reinforcement_factor: float = 10.0
    max_reinforcements: int = 4
    warn: bool = True

    def __post_init__(self):
        if self.warm_start not in ("none", "neighbour"):
            raise ValueError(f"warm_start must be 'none' or 'neighbour', got {self.warm_start!r}")
        if self.control_limits not in ("box", "clip"):
            raise ValueError(f"control_limits must be 'box' or 'clip', got {self.control_limits!r}")
        if self.regularization not in ("control", "state"):
            raise ValueError(f"regularization must be 'control' or 'state', got {self.regularization!r}")
        if self.derivative_skip < 1 or self.final_derivative_skip < 1:
            raise ValueError(
                f"derivative_skip and final_derivative_skip must be >= 1, got {self.derivative_skip}, "
                f"{self.final_derivative_skip}"
            )
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if not self.reinforcement_factor > 1 or self.max_reinforcements < 0:
            raise ValueError(
                f"reinforcement_factor must be > 1 and max_reinforcements >= 0, got "
                f"{self.reinforcement_factor}, {self.max_reinforcements}"
            )

    def cache_key(self):
        """:returns: the planner's settings, for :func:`ppl_ige.handlers.fingerprint`."""
        return ("ILQG",) + tuple(getattr(self, f.name) for f in dataclasses.fields(self))

    # ------------------------------------------------------------------ entry point
    def __call__(self, body: BodyLike, task: TrajectoryTask, start=None, warm_start=None,
                 horizon=None) -> Plan:
        """Plan every goal of ``task`` for ``body``.

        :param body: a :class:`~ppl_ige.physics.world.Body`.
        :param task: a task (the protocol in :mod:`ppl_ige.planning.tasks`).
        :param start: start state (nx,) or (*b, nx) (default ``body.start``).
        :param warm_start: a plan or controls (..., T, nu) to start every goal from.
        :param horizon: T, in control steps (default ``body.horizon``).
        :returns: the :class:`~ppl_ige.planning.plan.Plan`, batch shape ``task.batch_shape``.
        """
        require(body, BodyLike, "ILQG")
        require(task, TrajectoryTask, "ILQG")
        task.validate(body)
        batch = tuple(task.batch_shape)
        N = int(np.prod(batch, dtype=int))
        if N == 0:
            raise ValueError(f"the task has no goals (batch shape {batch})")
        T = int(body.horizon if horizon is None else horizon)
        if T < 1:
            raise ValueError(f"horizon must be >= 1, got {T}")
        x0 = body.start if start is None else np.asarray(start, dtype=float)
        if x0.ndim == 0 or x0.shape[-1] != body.nx:
            raise ValueError(f"start must have last dimension nx={body.nx}, got shape {x0.shape}")
        try:
            x0 = np.broadcast_to(x0, (*batch, body.nx)).reshape(N, body.nx).copy()
        except ValueError:
            raise ValueError(
                f"start of shape {x0.shape} does not broadcast to the task's batch {batch}"
            ) from None
        timing = dict.fromkeys(("derivatives", "cost_derivatives", "backward", "forward", "final"), 0.0)
        t0 = time.perf_counter()
        idx = np.arange(N)
        if warm_start is not None:
            U = _as_plan_controls(warm_start, batch, T, body.nu)
            out = self._solve(body, task, x0, U, idx, timing)
        elif self.warm_start == "neighbour" and N > 1:
            out = self._solve_neighbours(body, task, x0, T, idx, timing)
        else:
            out = self._solve(body, task, x0, self._hold_controls(body, x0, T), idx, timing)
        X, U, J, iters, conv, lam = out
        tolerance = getattr(task, "tolerance", None)
        err = task.error(body, X[:, -1], idx)
        far = np.zeros(N)
        if tolerance is not None:
            short = np.flatnonzero(err > tolerance)
            if len(short) and hasattr(task, "out_of_reach"):
                far[short] = task.out_of_reach(body, x0[short], idx[short])
            task, err = self._reinforce(body, task, x0, (X, U, J, iters, conv, lam), idx, err, far, timing)
        reached = np.ones(N, bool) if tolerance is None else err <= tolerance
        conv = conv & reached
        t1 = time.perf_counter()
        A, B, K = self._final_gains(body, task, X, U, idx, lam)
        timing["final"] = time.perf_counter() - t1
        timing["total"] = time.perf_counter() - t0
        if self.warn:
            warn_unfinished_goals(N, conv, reached, far, err, tolerance)
        r = lambda a: a.reshape(batch + a.shape[1:])
        return Plan(
            states=r(X),
            controls=r(U),
            gains=r(K),
            A=r(A),
            B=r(B),
            cost=r(J),
            iterations=r(iters),
            converged=r(conv),
            final_error=r(err),
            dt=body.dt,
            reached=r(reached),
            out_of_reach=r(far),
            timing=timing,
        )

    def _final_gains(self, body, task, X, U, idx, lam):
        """``A``, ``B`` around the final nominal and the feedback gains of a last backward pass
        (``lambda = 0``; a goal whose ``Q_uu`` is then not positive definite keeps its own lambda)."""
        A, B = body.linearize(X, U, self.final_derivative_skip, self.threads, self.fd_eps)
        derivs = task.derivatives(body, X, U, idx)
        check = not getattr(task, "gauss_newton", False)
        box = self._step_bounds(body, U)
        _, K, _, ok = backward_pass(A, B, *derivs, np.zeros(len(idx)), check=check, bounds=box)
        if not ok.all():
            _, K2, _, _ = backward_pass(A, B, *derivs, np.maximum(lam, self.lambda_min), self.regularization,
                                        bounds=box)
            K = np.where(ok[:, None, None, None], K, K2)
        return A, B, K

    def _step_bounds(self, body, U):
        """``(u_lo - U, u_hi - U)`` for the box-constrained step, or None (no limited control,
        or ``control_limits="clip"``)."""
        if self.control_limits == "clip" or not body._ctrl_limited.any():
            return None
        return body._ctrl_lo - U, body._ctrl_hi - U

    def _reinforce(self, body, task, x0, out, idx, err, far, timing):
        """Re-plan the goals that stop outside ``task.tolerance`` (but within reach) with their
        final-state weights raised, each from its own controls; updates ``out``'s arrays in place.

        :returns: the task with the final weights every goal ended with, and the final errors (N,).
        """
        X, U, J, iters, conv, lam = out
        factors = np.ones(len(idx))
        for _ in range(self.max_reinforcements):
            need = np.flatnonzero((err > task.tolerance) & (far == 0))
            if len(need) == 0:
                break
            factors[need] *= self.reinforcement_factor
            harder = task.reinforced(factors)
            Xs, Us, Js, its, cv, lm = self._solve(body, harder, x0[need], U[need], idx[need], timing)
            X[need], U[need], J[need], conv[need], lam[need] = Xs, Us, Js, cv, lm
            iters[need] += its
            err[need] = task.error(body, Xs[:, -1], idx[need])
        if np.any(factors != 1):
            task = task.reinforced(factors)
        return task, err

    @staticmethod
    def _hold_controls(body, x0, T):
        """Controls that hold the start still (gravity compensation), ``(N, T, nu)``."""
        if body.gravity_compensated:
            return np.zeros((x0.shape[0], T, body.nu))
        ug = body.gravity_compensation(x0[:, : body.nq])
        return np.repeat(ug[:, None], T, axis=1)

    def _solve_neighbours(self, body, task, x0, T, idx, timing):
        pts = task.goal_points(idx)
        seed = int(np.argmin(np.linalg.norm(pts - pts.mean(0), axis=1)))
        one = slice(seed, seed + 1)
        first = self._solve(body, task, x0[one], self._hold_controls(body, x0[one], T), idx[one], timing)
        rest = np.setdiff1d(idx, [seed])
        U = np.repeat(first[1], len(rest), axis=0)
        second = self._solve(body, task, x0[rest], U, idx[rest], timing)
        out = [np.empty((len(idx),) + a.shape[1:], a.dtype) for a in first]
        for o, a, b in zip(out, first, second):
            o[seed] = a[0]
            o[rest] = b
        return tuple(out)

    # ------------------------------------------------------------------ the iterations
    def _rollout_cost(self, body, task, x0, U, K, Xref, idx):
        X, Ua = body.closed_loop(x0, U, K, Xref)
        return X, Ua, task.cost(body, X, Ua, idx)

    def _solve(self, body, task, x0, U, idx, timing):
        """Iterate on the goals ``idx`` from controls ``U (N,T,nu)``; returns X, U, J, iters, conv, lam."""
        N = len(idx)
        f = self.lambda_factor
        tc = time.perf_counter()
        X = body.rollout(x0, U, self.threads)
        U = body.clip_controls(U)
        J = task.cost(body, X, U, idx)
        timing["forward"] += time.perf_counter() - tc
        lam = np.full(N, float(self.lambda_init))
        dlam = np.ones(N)
        iters = np.zeros(N, dtype=int)
        conv = np.zeros(N, dtype=bool)
        active = np.ones(N, dtype=bool)
        alphas = np.asarray(self.alphas, dtype=float)
        check = not getattr(task, "gauss_newton", False)
        for _ in range(self.max_iterations):
            a = np.flatnonzero(active)
            if len(a) == 0:
                break
            iters[a] += 1
            tc = time.perf_counter()
            A, B = body.linearize(X[a], U[a], self.derivative_skip, self.threads, self.fd_eps)
            t1 = time.perf_counter()
            lx, lu, lxx, luu, lux = task.derivatives(body, X[a], U[a], idx[a])
            t2 = time.perf_counter()
            timing["derivatives"] += t1 - tc
            timing["cost_derivatives"] += t2 - t1
            k, K, dV = self._backward(A, B, (lx, lu, lxx, luu, lux), a, lam, dlam, active, check,
                                      self._step_bounds(body, U[a]))
            timing["backward"] += time.perf_counter() - t2
            live = active[a]
            # gradient-norm stop
            gnorm = np.mean(np.max(np.abs(k) / (np.abs(U[a]) + 1.0), axis=-1), axis=-1)
            small = live & (gnorm < self.tol_grad) & (lam[a] < 1e-5)
            if small.any():
                g = a[small]
                dlam[g] = np.minimum(dlam[g] / f, 1.0 / f)
                lam[g] = lam[g] * dlam[g] * (lam[g] > self.lambda_min)
                conv[g] = True
                active[g] = False
                live &= ~small
            s = np.flatnonzero(live)
            if len(s) == 0:
                continue
            tc = time.perf_counter()
            Xn, Un, Jn, acc = self._line_search(
                body, task, x0[a[s]], X[a[s]], U[a[s]], J[a[s]], k[s], K[s], dV[s], idx[a[s]], alphas
            )
            timing["forward"] += time.perf_counter() - tc
            g = a[s]
            ga = g[acc]
            dcost = J[ga] - Jn[acc]
            X[ga], U[ga], J[ga] = Xn[acc], Un[acc], Jn[acc]
            dlam[ga] = np.minimum(dlam[ga] / f, 1.0 / f)
            lam[ga] = lam[ga] * dlam[ga] * (lam[ga] > self.lambda_min)
            done = ga[dcost < self.tol_fun]
            conv[done] = True
            active[done] = False
            gr = g[~acc]
            dlam[gr] = np.maximum(dlam[gr] * f, f)
            lam[gr] = np.maximum(lam[gr] * dlam[gr], self.lambda_min)
            active[gr[lam[gr] > self.lambda_max]] = False
        return X, U, J, iters, conv, lam

    def _backward(self, A, B, derivs, a, lam, dlam, active, check, box):
        """The backward pass of the goals ``a``; a goal whose ``Q_uu`` is not positive definite
        raises its lambda and retries (given up above ``lambda_max``: ``active`` False). Updates
        ``lam``, ``dlam``, ``active`` in place; returns ``k``, ``K``, ``dV``."""
        f = self.lambda_factor
        N, T, nx, nu = B.shape
        k, K, dV = np.zeros((N, T, nu)), np.zeros((N, T, nu, nx)), np.zeros((N, 2))
        todo = np.arange(N)
        while len(todo):
            bounds = None if box is None else (box[0][todo], box[1][todo])
            kk, KK, dd, ok = backward_pass(A[todo], B[todo], *(d[todo] for d in derivs), lam[a[todo]],
                                           self.regularization, check, bounds)
            k[todo], K[todo], dV[todo] = kk, KK, dd
            bad = todo[~ok]
            if len(bad):
                g = a[bad]
                dlam[g] = np.maximum(dlam[g] * f, f)
                lam[g] = np.maximum(lam[g] * dlam[g], self.lambda_min)
                over = lam[g] > self.lambda_max
                active[g[over]] = False
                bad = bad[~over]
            todo = bad
        return k, K, dV

    def _line_search(self, body, task, x0, X, U, J, k, K, dV, idx, alphas):
        """Closed-loop forward passes, step sizes largest first, each batched over the goals
        that have not yet accepted one; returns the accepted X, U, J per goal and which accepted."""
        Xn, Un, Jn = X.copy(), U.copy(), J.copy()
        acc = np.zeros(len(idx), dtype=bool)
        for alpha in alphas:
            r = np.flatnonzero(~acc)
            if len(r) == 0:
                break
            Xs, Us, Js = self._rollout_cost(body, task, x0[r], U[r] + alpha * k[r], K[r], X[r], idx[r])
            expected = -alpha * (dV[r, 0] + alpha * dV[r, 1])
            dcost = J[r] - Js
            z = np.where(expected > 0, dcost / np.where(expected > 0, expected, 1.0), np.sign(dcost))
            ok = (z > self.z_min) & np.isfinite(Js)
            g = r[ok]
            Xn[g], Un[g], Jn[g] = Xs[ok], Us[ok], Js[ok]
            acc[g] = True
        return Xn, Un, Jn, acc
