"""The array helpers shared by the learned-local-models modules (the symmetric part is the engine's
one :func:`ppl_ige.linalg.symmetrized`)."""

from __future__ import annotations

import numpy as np

from ...linalg import symmetrized

__all__ = ["check_finite", "symmetrized"]


def check_finite(name: str, a) -> np.ndarray:
    """``a`` as a float array; raises ``ValueError`` naming ``name`` if it holds NaN or inf."""
    a = np.asarray(a, float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return a
