"""The local models' fit on the ADROIT pen: the mixture's responsibilities in one pass over all steps
(``fit_dynamics`` now) against one pass per step (as before issue 17), on the same rollouts.

Per step t the dynamics fit needs the responsibilities of the step's N points under the mixture
prior; computing them step by step factorizes every component's covariance T times. Both versions
are timed on 5 rollouts of T = 30 steps (the learner's batch) of a pen controller after 4
iterations, with mixtures of 6 and of 30 components fitted to 20 rollouts; best of 5.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_fit_dynamics.py
"""

from __future__ import annotations

import time
import warnings

import numpy as np


def best_seconds(fn, repeats: int = 5) -> float:
    """The fastest of ``repeats`` calls of ``fn()``, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> int:
    from ppl_ige.models.manipulation.adroit_pen import LEARNER_OPTIONS, pen_task
    from ppl_ige.physics.adroit import build_adroit
    from ppl_ige.planning.local_models import LearnedLocalModels, rollouts
    from ppl_ige.planning.local_models.dynamics import fit_dynamics, niw_posterior
    from ppl_ige.planning.local_models.mixture import fit_gaussian_mixture

    warnings.simplefilter("ignore")
    pen = build_adroit("pen", horizon=30)
    task = pen_task(pen, "yaw+", horizon=30)
    plan = LearnedLocalModels(iterations=4, samples=5, seed=0, **LEARNER_OPTIONS)(pen, task)
    X, U = rollouts(pen, pen.start, plan.controller, 20, np.random.default_rng(0))
    pooled = np.concatenate([X[:, :-1], U, X[:, 1:]], axis=2).reshape(-1, 2 * pen.nx + pen.nu)
    Xb, Ub = X[:5], U[:5]
    for K in (6, 30):
        gmm = fit_gaussian_mixture(pooled, K, rng=0)

        def per_step():
            for t in range(Ub.shape[1]):
                points = np.concatenate([Xb[:, t], Ub[:, t], Xb[:, t + 1]], axis=1)
                weights = np.exp(gmm.log_responsibilities(points)).mean(0)
                mu0, sigma0 = gmm.moment_match(weights)
                niw_posterior(points, mu0, sigma0, 1.0)

        before = best_seconds(per_step)
        now = best_seconds(lambda: fit_dynamics(Xb, Ub, prior=gmm))
        print(
            f"{K} components: responsibilities per step (without the conditioning) {1000 * before:.0f} ms; "
            f"fit_dynamics, one pass, with the conditioning {1000 * now:.0f} ms; ratio {before / now:.1f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
