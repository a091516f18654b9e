"""Two small array helpers shared by the learned-local-models modules."""

from __future__ import annotations

import numpy as np


def symmetrize(a: np.ndarray) -> np.ndarray:
    """``(a + a') / 2`` over the last two axes of ``a`` (..., n, n)."""
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def check_finite(name: str, a) -> np.ndarray:
    """``a`` as a float array; raises ``ValueError`` naming ``name`` if it holds NaN or inf."""
    a = np.asarray(a, float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return a
