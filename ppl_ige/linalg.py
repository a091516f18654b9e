"""Small linear-algebra helpers every layer of the engine shares (numpy arrays and torch tensors)."""

from __future__ import annotations

import numpy as np

__all__ = ["symmetrized"]


def symmetrized(A):
    """``(A + Aᵀ) / 2`` over the last two axes: the symmetric part of a covariance or Hessian that
    rounding has made slightly asymmetric.

    :param A: ``(..., n, n)`` numpy array or torch tensor.
    :returns: the same type and shape.
    """
    return 0.5 * (A + (A.swapaxes(-1, -2) if isinstance(A, np.ndarray) else A.transpose(-1, -2)))
