"""The learned-local-models planner (Kumar, Todorov & Levine 2016; Levine & Abbeel 2014).

:class:`LearnedLocalModels` improves a time-varying linear-Gaussian controller
``p(u_t | x_t) = N(K_t x_t + k_t, Σ_t)`` from its own trials. Each iteration

1. runs N rollouts of the current controller on the body (:func:`rollouts`, the real
   MuJoCo physics);
2. fits per-step linear-Gaussian dynamics under a Gaussian-mixture prior over the pooled
   transitions of recent rollouts (:func:`~ppl_ige.planning.local_models.fit_dynamics`);
3. improves the controller by LQG under a trust region ``KL(p_new || p_old) <= ε``
   (:func:`~ppl_ige.planning.local_models.kl_constrained_update`);
4. adapts the step ``ε`` from the improvement the old model predicted against the one the
   new model measures (:func:`~ppl_ige.planning.local_models.adapted_step_multiplier`).

It is the planner object behind ``ppl_ige.plan``
(``ige.plan(body, task, planner=LearnedLocalModels(...))``) and returns a
:class:`LocalModelsPlan` with the same ``states / controls / gains / A / B`` fields an iLQG
plan has, so the EKF likelihood (``ppl_ige.distributions.TrajectoryLikelihood``) scores
observed behaviour under a learned skill exactly as under a planned one.

A task is either an exact quadratic with ``horizon`` (T), ``expansion() -> (C (T+1, nz, nz),
c (T+1, nz), c0 (T+1,))`` (the cost ``l_t(z) = 1/2 z'C_t z + c_t'z + c0_t`` in
``z = [x; u]``, the last row a function of x only) and ``total_cost(states, controls)``
(:class:`ppl_ige.planning.tasks.QuadraticTask`), or any task of the task protocol of
:mod:`ppl_ige.planning.tasks` (e.g. ``ReachTask``), expanded to second order about the
latest rollouts' mean at every iteration, with the horizon ``body.horizon``. A body needs
``nx, nu, start`` and ``closed_loop(x0, U, K, X_ref, noise)`` (:class:`ppl_ige.physics.Body`),
or ``rollout_policy(x0, policy, T) -> (states, controls)``, or ``step(x, u) -> x'``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from .dynamics import LinearGaussianDynamics, fit_dynamics
from .lqg import (
    LinearGaussianController,
    adapted_step_multiplier,
    expected_cost,
    kl_constrained_update,
    trajectory_distribution,
)
from .mixture import fit_gaussian_mixture

__all__ = ["IterationRecord", "LocalModelsPlan", "rollouts", "LearnedLocalModels"]


@dataclass
class IterationRecord:
    """One learning iteration (the last record of a run has NaN for the step's fields).

    :param cost: the mean sample cost of the controller that ran.
    :param epsilon: the KL step ε taken (nats).
    :param eta: the dual variable η found.
    :param kl: the KL divergence reached.
    :param predicted_cost: the new controller's expected cost under the fitted model.
    :param seconds_rollouts: seconds spent rolling out.
    :param seconds_fitting: seconds spent fitting (mixture prior, dynamics, cost expansion).
    :param seconds_lqg: seconds spent in the KL-bounded LQG step.
    :param controller: the controller that ran (the one ``cost`` is of), so a learning curve can
        be evaluated afresh, e.g. without exploration noise or from other starts.
    """

    cost: float
    epsilon: float
    eta: float
    kl: float
    predicted_cost: float
    seconds_rollouts: float
    seconds_fitting: float
    seconds_lqg: float
    controller: LinearGaussianController | None = field(default=None, repr=False, compare=False)


@dataclass
class LocalModelsPlan:
    """A learned skill: the final controller and the local models fitted to its rollouts.

    :param states: (T+1, nx) the mean of the final controller's rollouts (``sample_states``).
    :param controls: (T, nu) the controller's mean control along them, ``K_t states_t + k_t``.
    :param gains: (T, nu, nx) the feedback ``K_t`` (``u = controls_t + gains_t (x - states_t)``).
    :param A: (T, nx, nx) and ``B`` (T, nx, nu): the learned dynamics' ``F_t = [A_t, B_t]``.
    :param controller: the final :class:`~ppl_ige.planning.local_models.LinearGaussianController`.
    :param dynamics: the last fitted :class:`~ppl_ige.planning.local_models.LinearGaussianDynamics`.
    :param costs: the mean sample cost of the initial controller and after every iteration
        (iterations + 1 of them).
    :param history: one :class:`IterationRecord` per batch of rollouts.
    :param sample_states: (N, T+1, nx) and ``sample_controls`` (N, T, nu): the last batch of rollouts.
    """

    states: np.ndarray
    controls: np.ndarray
    gains: np.ndarray
    A: np.ndarray
    B: np.ndarray
    controller: LinearGaussianController = field(repr=False)
    dynamics: LinearGaussianDynamics = field(repr=False)
    costs: list
    history: list = field(repr=False)
    sample_states: np.ndarray = field(repr=False)
    sample_controls: np.ndarray = field(repr=False)

    @property
    def horizon(self) -> int:
        """T, the number of control steps."""
        return self.controls.shape[0]

    @property
    def cost(self) -> float:
        """The final controller's mean sample cost."""
        return self.costs[-1]


def rollouts(body, x0, ctrl: LinearGaussianController, n: int, rng: np.random.Generator):
    """Closed-loop rollouts of ``u_t = K_t x_t + k_t + chol(cov_t) ε_t``, ``ε_t ~ N(0, I)``.

    Uses ``body.closed_loop`` (one ``mujoco.batch`` call) where the body has it, else
    ``body.rollout_policy``, else ``body.step``.

    :param x0: (nx,) the start state.
    :param ctrl: the controller (T steps).
    :param n: the number of rollouts.
    :param rng: the generator of the exploration noise.
    :returns: states (n, T+1, nx) and the applied (clamped) controls (n, T, nu).
    """
    T, nu = ctrl.k.shape
    chol = ctrl.cholesky()
    noise = np.einsum("tij,ntj->nti", chol, rng.standard_normal((n, T, nu)))
    if hasattr(body, "closed_loop"):
        zeros = np.zeros((n, T + 1, len(x0)))
        return body.closed_loop(
            np.tile(x0, (n, 1)), np.tile(ctrl.k, (n, 1, 1)), np.tile(ctrl.K, (n, 1, 1, 1)), zeros, noise
        )
    Xs, Us = [], []
    for i in range(n):
        policy = lambda t, x, i=i: ctrl.K[t] @ x + ctrl.k[t] + noise[i, t]
        if hasattr(body, "rollout_policy"):
            X, U = body.rollout_policy(x0, policy, T)
        else:
            X, U = np.empty((T + 1, len(x0))), np.empty((T, nu))
            X[0] = x0
            for t in range(T):
                U[t] = policy(t, X[t])
                X[t + 1] = body.step(X[t], U[t])
        Xs.append(X)
        Us.append(U)
    return np.stack(Xs), np.stack(Us)


class _TaskCost:
    """The cost interface the learner needs, over either kind of task.

    A task with ``expansion()`` (an exact quadratic, e.g. ``QuadraticTask``) is used as is.
    A task of the task protocol (``cost(body, X, U, idx)``, ``derivatives(...)``, e.g.
    ``ReachTask``) is expanded to second order about the mean of the latest rollouts, as in
    guided policy search; the constants are set so the expansion's total equals the task's
    cost at that mean. The horizon is ``task.horizon`` or else ``body.horizon``.

    :param body: the body the task is for.
    :param task: the task.
    """

    def __init__(self, body, task):
        self.body, self.task = body, task
        self.exact = hasattr(task, "expansion")
        horizon = getattr(task, "horizon", None)
        self.horizon = int(horizon if horizon is not None else body.horizon)
        if self.exact:
            C, c, *rest = task.expansion()
            c0 = rest[0] if rest else np.zeros(len(C))
            self._fixed = (np.asarray(C, float), np.asarray(c, float), np.asarray(c0, float))

    def total_cost(self, X, U) -> np.ndarray:
        """Total costs (N,) of X (N, T+1, nx), U (N, T, nu)."""
        if hasattr(self.task, "total_cost"):
            return np.asarray(self.task.total_cost(X, U), float)
        return np.asarray(self.task.cost(self.body, X, U, np.zeros(len(X), dtype=int)), float)

    def expansion(self, X, U):
        """The cost's quadratic expansion about the mean of rollouts X (N, T+1, nx), U (N, T, nu).

        :returns: ``(C, c, c0)``, shapes (T+1, nz, nz), (T+1, nz), (T+1,).
        """
        if self.exact:
            return self._fixed
        xm, um = X.mean(0, keepdims=True), U.mean(0, keepdims=True)
        lx, lu, lxx, luu, lux = self.task.derivatives(self.body, xm, um, np.zeros(1, dtype=int))
        T, nx, nu = um.shape[1], xm.shape[2], um.shape[2]
        nz = nx + nu
        C = np.zeros((T + 1, nz, nz))
        g = np.zeros((T + 1, nz))
        C[:, :nx, :nx] = lxx[0]
        C[:T, nx:, nx:] = luu[0]
        C[:T, nx:, :nx] = lux[0]
        C[:T, :nx, nx:] = np.swapaxes(lux[0], 1, 2)
        g[:, :nx] = lx[0]
        g[:T, nx:] = lu[0]
        z = np.zeros((T + 1, nz))
        z[:, :nx] = xm[0]
        z[:T, nx:] = um[0]
        c = g - np.einsum("tij,tj->ti", C, z)
        c0 = np.zeros(T + 1)
        c0[-1] = self.total_cost(xm, um)[0] - np.sum(
            0.5 * np.einsum("ti,tij,tj->t", z, C, z) + np.einsum("ti,ti->t", c, z)
        )
        return C, c, c0


@dataclass(frozen=True)
class LearnedLocalModels:
    """The learned-local-models planner: ``planner(body, task) -> LocalModelsPlan``.

    :param iterations: learning iterations (each: rollouts, fit, one KL-bounded LQG step).
    :param samples: rollouts per iteration (N); the data budget is ``samples * (iterations + 1)``.
    :param kl_step: base KL step per time step; ``ε = kl_step * T * multiplier``.
    :param init_std: exploration std of the initial controller (control units).
    :param init_controls: the initial controller's mean control (nu,), default ``body.u_rest``.
    :param prior_strength: pseudo-observations of the mixture prior (GPS: 1).
    :param pooled_rollouts: how many recent rollouts the mixture is fitted to.
    :param samples_per_cluster: cluster count ``= clip(pooled points / this, 2, max_clusters)``.
    :param max_clusters: at most this many mixture components.
    :param seed: seed of the exploration noise and the mixture's initialization.
    :param progress: show a tqdm progress bar on stderr.

    Calling it runs the learning loop (:meth:`learn`) and returns the final plan; pass
    ``callback(i, record)`` to watch each iteration. No state is kept between calls: the
    same planner, body, task and seed give the same plan.
    """

    iterations: int = 10
    samples: int = 5
    kl_step: float = 0.2
    init_std: float = 0.2
    init_controls: tuple | None = None
    prior_strength: float = 1.0
    pooled_rollouts: int = 20
    samples_per_cluster: int = 20
    max_clusters: int = 50
    seed: int = 0
    progress: bool = False

    def __post_init__(self):
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ValueError(f"LearnedLocalModels: iterations must be an integer >= 0, got {self.iterations}")
        if int(self.samples) != self.samples or self.samples < 1:
            raise ValueError(f"LearnedLocalModels: samples must be an integer >= 1, got {self.samples}")
        for name in ("kl_step", "init_std", "prior_strength"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"LearnedLocalModels: {name} must be positive, got {v}")

    def cache_key(self):
        """The key ``ige.handlers.cache`` memoizes plans by (every field but ``progress``)."""
        return (
            "LearnedLocalModels",
            *(getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "progress"),
        )

    def __call__(self, body, task, start=None, callback=None, **_):
        """:meth:`learn`; other keyword options of the planner protocol are ignored."""
        return self.learn(body, task, start=start, callback=callback)

    def initial_controller(self, body, horizon: int) -> LinearGaussianController:
        """``u_t ~ N(u0, init_std^2 I)``: u0 is ``init_controls``, else ``body.u_rest`` (a
        body's resting control), else zero (hold still, for a gravity-compensated body).

        :param horizon: T, the number of steps.
        """
        if self.init_controls is not None:
            u0 = np.asarray(self.init_controls, float)
        else:
            u0 = np.asarray(getattr(body, "u_rest", np.zeros(body.nu)), float)
        if u0.shape != (body.nu,):
            raise ValueError(
                f"LearnedLocalModels: init_controls must have shape ({body.nu},), got {u0.shape}"
            )
        return LinearGaussianController.constant(u0, self.init_std, body.nx, horizon)

    # 90 lines: one iteration of Levine & Abbeel (2014), rollouts -> fit -> LQG under the KL bound ->
    # the step-size update, reads best as one loop; its pieces are already functions of their own.
    def learn(self, body, task, start=None, callback=None) -> LocalModelsPlan:
        """Run the learning loop (the four steps of :mod:`ppl_ige.planning.local_models.learner`).

        :param body: the body (see the module docstring for what it needs).
        :param task: the task: an exact quadratic or one of the task protocol.
        :param start: (nx,) the start state, default ``body.start``.
        :param callback: ``callback(i, record)`` after every improvement step.
        :returns: the :class:`LocalModelsPlan` of the final controller.
        """
        rng = np.random.default_rng(self.seed)
        cost_fn = _TaskCost(body, task)
        T = cost_fn.horizon
        x0 = np.asarray(body.start if start is None else start, float)
        if x0.shape != (body.nx,):
            raise ValueError(f"LearnedLocalModels: start must have shape ({body.nx},), got {x0.shape}")
        ctrl = self.initial_controller(body, T)
        step_mult, eta = 1.0, 1.0
        pool_X, pool_U = [], []
        gmm = None
        costs, history = [], []
        previous = None
        bar = None
        if self.progress:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=self.iterations + 1, desc=f"learning {getattr(task, 'name', 'task')}", leave=False
            )
        for i in range(self.iterations + 1):
            t0 = time.perf_counter()
            X, U = rollouts(body, x0, ctrl, self.samples, rng)
            cost = float(np.mean(cost_fn.total_cost(X, U)))
            costs.append(cost)
            t1 = time.perf_counter()
            pool_X = (pool_X + list(X))[-self.pooled_rollouts :]
            pool_U = (pool_U + list(U))[-self.pooled_rollouts :]
            pts = np.concatenate(
                [np.stack(pool_X)[:, :-1], np.stack(pool_U), np.stack(pool_X)[:, 1:]], axis=2
            )
            pts = pts.reshape(-1, pts.shape[-1])
            K = int(np.clip(len(pts) // self.samples_per_cluster, 2, self.max_clusters))
            gmm = fit_gaussian_mixture(
                pts, K, rng=rng, init=gmm if gmm is not None and len(gmm.weights) == K else None
            )
            dyn = fit_dynamics(X, U, prior=gmm, strength=self.prior_strength)
            C, c, c0 = expansion = cost_fn.expansion(X, U)
            t2 = time.perf_counter()
            if previous is not None:
                step_mult = adapted_step_multiplier(*previous, ctrl, dyn, expansion, step_mult)
            if i == self.iterations:
                history.append(
                    IterationRecord(cost, np.nan, np.nan, np.nan, np.nan, t1 - t0, t2 - t1, 0.0, ctrl)
                )
                if bar is not None:
                    bar.update()
                break
            epsilon = self.kl_step * T * step_mult
            new, eta, kl = kl_constrained_update(dyn, C, c, ctrl, epsilon, eta=eta)
            mu, sigma = trajectory_distribution(dyn, new)
            predicted = expected_cost(C, c, c0, mu, sigma)
            t3 = time.perf_counter()
            previous = (dyn, ctrl, expansion)
            record = IterationRecord(cost, epsilon, eta, kl, predicted, t1 - t0, t2 - t1, t3 - t2, ctrl)
            history.append(record)
            if callback is not None:
                callback(i, record)
            if bar is not None:
                bar.update()
                bar.set_postfix(cost=f"{cost:.3g}")
            ctrl = new
        if bar is not None:
            bar.close()
        # The nominal is the mean of the final controller's rollouts on the body, where the local
        # models were fitted, not the models' own prediction from x_0, which compounds every
        # step's misfit over T steps (on the ADROIT pen, its spin by up to 3.8 rad in 30 steps).
        states = X.mean(0)
        nx = body.nx
        return LocalModelsPlan(
            states=states,
            controls=np.einsum("tij,tj->ti", ctrl.K, states[:-1]) + ctrl.k,
            gains=ctrl.K.copy(),
            A=dyn.F[:, :, :nx].copy(),
            B=dyn.F[:, :, nx:].copy(),
            controller=ctrl,
            dynamics=dyn,
            costs=costs,
            history=history,
            sample_states=X,
            sample_controls=U,
        )
