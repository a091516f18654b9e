"""A planner for continuous goals: each goal planned once, warm-started from its nearest neighbour."""

from __future__ import annotations

import numpy as np

from .default import planner_for
from .plan import Plan
from .tasks import ReachTask

__all__ = ["PlanBank"]


class PlanBank:
    """A planner for continuous targets: each target planned once, warm-started from its nearest neighbour.

    ``bank(body, task)`` (the planner protocol of ``ige.plan``) returns the plans of
    ``task.targets`` ``(*b, 3)``: targets planned before are served from the bank; the new ones are
    planned in one batched iLQG call, each starting from the controls of the nearest target
    already in the bank (warm starts from a neighbouring goal's plan, docs/architecture.md, Batching).

    :param body: the arm.
    :param planner: an ``ILQG`` (default: :func:`~ppl_ige.planning.planner_for`'s).
    :param seeds: plans to start the bank with (a batched ``Plan``) and their targets (n, 3).
    """

    def __init__(self, body, planner=None, seeds: tuple[Plan, np.ndarray] | None = None):
        self.body = body
        self.planner = planner if planner is not None else planner_for(body)
        self.points = np.zeros((0, 3))
        self.arrays: dict = {k: [] for k in Plan._ARRAYS + Plan._OPTIONAL}
        self.index: dict = {}
        self.dt = body.dt
        self.planned = 0
        self.served = 0
        if seeds is not None:
            self._add(seeds[0], np.asarray(seeds[1], dtype=float).reshape(-1, 3))

    def cache_key(self):
        planner = self.planner.cache_key() if hasattr(self.planner, "cache_key") else repr(self.planner)
        return ("PlanBank", self.body.cache_key(), planner)

    def __len__(self) -> int:
        return len(self.points)

    def _add(self, plan: Plan, targets: np.ndarray) -> None:
        n, nb = len(targets), len(plan.batch_shape)
        if plan.reached is None or plan.out_of_reach is None:
            raise ValueError("PlanBank: seed plans must say which goals were reached (plan them with ILQG)")
        for k in Plan._ARRAYS + Plan._OPTIONAL:
            a = np.asarray(getattr(plan, k))
            self.arrays[k].extend(a.reshape(n, *a.shape[nb:]))
        for i, p in enumerate(targets):
            self.index[p.tobytes()] = len(self.points) + i
        self.points = np.concatenate([self.points, targets])

    def __call__(self, body, task: ReachTask, **options) -> Plan:
        if body is not self.body:
            raise ValueError("PlanBank: planned for a different body than the bank's")
        targets = np.ascontiguousarray(task.targets, dtype=float)
        flat = targets.reshape(-1, 3)
        new = {p.tobytes(): p for p in flat if p.tobytes() not in self.index}
        if new:
            pts = np.stack(list(new.values()))
            sub = task.with_targets(pts)
            warm = None
            if len(self.points):
                nearest = np.linalg.norm(pts[:, None] - self.points[None], axis=-1).argmin(1)
                warm = np.stack([self.arrays["controls"][j] for j in nearest])
            self._add(self.planner(body, sub, warm_start=warm, **options), pts)
            self.planned += len(pts)
        self.served += len(flat) - len(new)
        rows = [self.index[p.tobytes()] for p in flat]
        batch = targets.shape[:-1]
        arrays = {k: np.stack([self.arrays[k][j] for j in rows]).reshape(*batch, *self.arrays[k][0].shape)
                  for k in Plan._ARRAYS + Plan._OPTIONAL}
        return Plan(dt=self.dt, **arrays)
