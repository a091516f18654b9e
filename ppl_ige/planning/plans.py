"""Plans of several goals made separately and stacked on a leading goal axis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["StackedPlan", "stack_plans"]


@dataclass
class StackedPlan:
    """Plans of K goals stacked on a leading axis: ``states`` (K, T+1, nx), ``controls``
    (K, T, nu), ``gains`` (K, T, nu, nx), ``A`` (K, T, nx, nx), ``B`` (K, T, nx, nu)."""

    states: np.ndarray
    controls: np.ndarray
    gains: np.ndarray
    A: np.ndarray
    B: np.ndarray


def stack_plans(plans) -> StackedPlan:
    """Stack plans with equal horizons (any objects with the five arrays) into a :class:`StackedPlan`."""
    return StackedPlan(
        *(
            np.stack([np.asarray(getattr(p, k)) for p in plans])
            for k in ("states", "controls", "gains", "A", "B")
        )
    )
