"""The Kalman filter's covariance step, written once for every filter of the engine.

For the linear-Gaussian model ``δ' = F δ + w``, ``w ~ N(0, Q)``, ``y = H δ + v``,
``v ~ N(0, R)`` (the linearized closed loop of :mod:`ppl_ige.distributions.trajectory`), one
frame takes the predicted covariance ``P = P_{t|t-1}`` to

    S = H P Hᵀ + R = L Lᵀ                      (innovation covariance, its Cholesky factor)
    W = L⁻¹ H P,   G = P Hᵀ S⁻¹ = Wᵀ L⁻¹        (the Kalman gain)
    P_{t|t}   = P - Wᵀ W = P - G S Gᵀ           (where the frame is seen; P where it is lost)
    P_{t+1|t} = F P_{t|t} Fᵀ + Q                (symmetrized: ``(A + Aᵀ) / 2``)

(Kalman 1960; the square-root arrangement ``W = L⁻¹ H P`` as in Anderson & Moore 1979,
*Optimal Filtering*, §6.5). :func:`covariance_step` is that one step, batched over any
leading axes of its arguments (a plan's goals, a table's durations, a grid's onsets), with
two backends chosen by the type of ``P``: numpy (``L⁻¹`` by ``inv``: faster on the tiny
matrices of these filters) and torch (``L⁻¹`` by a triangular solve). The precomputed
schedule (:mod:`.precompute`), the online and relinearized filters (:mod:`.filter`,
:mod:`.trajectory`) and the timed model's tables and filters (``ppl_ige.goals.timing``) all
call it; the tests hold both backends to each other and to the textbook closed form.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from ..linalg import symmetrized

__all__ = ["KalmanStep", "covariance_step", "symmetrized"]


class KalmanStep(NamedTuple):
    """One covariance step (module docstring); ``*b`` is the broadcast batch of the inputs.

    :param L: ``(*b, m, m)`` lower Cholesky factor of ``S = H P Hᵀ + R``.
    :param Linv: ``(*b, m, m)`` its inverse.
    :param W: ``(*b, m, n)`` ``L⁻¹ H P``.
    :param gain: ``(*b, n, m)`` ``G = P Hᵀ S⁻¹``.
    :param P_filtered: ``(*b, n, n)`` ``P_{t|t}`` (``P`` where the frame is not seen).
    :param P_next: ``(*b, n, n)`` ``P_{t+1|t}``, or None when no ``F`` was given.
    """

    L: np.ndarray | torch.Tensor
    Linv: np.ndarray | torch.Tensor
    W: np.ndarray | torch.Tensor
    gain: np.ndarray | torch.Tensor
    P_filtered: np.ndarray | torch.Tensor
    P_next: np.ndarray | torch.Tensor | None


def covariance_step(P, H, R, F=None, Q=None, seen=True) -> KalmanStep:
    """The covariance recursion of one frame of the Kalman filter (module docstring).

    :param P: ``(*b, n, n)`` the predicted covariance ``P_{t|t-1}`` (numpy or torch float64;
        its type picks the backend, the others are converted to it).
    :param H: ``(*b, m, n)`` the observation Jacobian.
    :param R: ``(m, m)`` (or batched) the observation noise covariance.
    :param F: ``(*b, n, n)`` the transition, or None: no prediction (``P_next`` is None).
    :param Q: ``(*b, n, n)`` the process noise covariance (with ``F``).
    :param seen: True, False, or a bool array broadcastable to ``*b``: where False the
        measurement update is skipped (a lost frame): ``P_{t|t} = P``.
    :returns: :class:`KalmanStep`.
    """
    if F is not None and Q is None:
        raise ValueError("covariance_step: F given without Q")
    if isinstance(P, np.ndarray) and isinstance(H, np.ndarray) and isinstance(R, np.ndarray) and (
            F is None or isinstance(F, np.ndarray) and isinstance(Q, np.ndarray)):
        return _numpy_step(P, H, R, F, Q, seen)  # the filters' loops: no conversion per frame
    if torch.is_tensor(P):
        return _torch_step(P, *(None if a is None else torch.as_tensor(a, dtype=P.dtype)
                                for a in (H, R, F, Q)), seen)
    return _numpy_step(np.asarray(P), *(None if a is None else np.asarray(a) for a in (H, R, F, Q)), seen)


def _numpy_step(P, H, R, F, Q, seen) -> KalmanStep:
    HP = H @ P
    S = HP @ H.swapaxes(-1, -2) + R
    L = np.linalg.cholesky(symmetrized(S))
    Linv = np.linalg.inv(L)
    W = Linv @ HP
    Wt = W.swapaxes(-1, -2)
    gain = Wt @ Linv
    if seen is True:
        Pf = P - Wt @ W
    elif seen is False:
        Pf = P
    else:
        Pf = P - np.where(np.asarray(seen)[..., None, None], Wt @ W, 0.0)
    Pn = None if F is None else symmetrized(F @ Pf @ F.swapaxes(-1, -2) + Q)
    return KalmanStep(L, Linv, W, gain, Pf, Pn)


def _torch_step(P, H, R, F, Q, seen) -> KalmanStep:
    HP = H @ P
    L = torch.linalg.cholesky(symmetrized(HP @ H.transpose(-1, -2) + R))
    eye = torch.eye(L.shape[-1], dtype=L.dtype).expand(L.shape)
    Linv = torch.linalg.solve_triangular(L, eye, upper=False)
    W = torch.linalg.solve_triangular(L, HP, upper=False)
    Wt = W.transpose(-1, -2)
    gain = Wt @ Linv
    if seen is True:
        Pf = P - Wt @ W
    elif seen is False:
        Pf = P
    else:
        Pf = P - torch.where(torch.as_tensor(seen)[..., None, None], Wt @ W, torch.zeros((), dtype=P.dtype))
    Pn = None if F is None else symmetrized(F @ Pf @ F.transpose(-1, -2) + Q)
    return KalmanStep(L, Linv, W, gain, Pf, Pn)
