"""How a person's hand paths curve: the mid-path offset of :class:`~.person_scene.PersonScene`.

For each labelled reach from start ``s`` to item ``g`` (unit direction ``ĝ``, length ``d``) the
hand's progress along the line is ``λ_t = ĝ·(y_t - s) / d``; where it first reaches one half
(linear interpolation between frames) the hand is at ``s + r``. Its offset across the line is
``P_g r`` with ``P_g = I - ĝĝᵀ``. One offset ``L`` for every item is the least-squares fit of the
projected offsets,

.. math::

    \\hat L = \\arg\\min_L \\sum_i \\lVert P_{g_i} (L - r_i) \\rVert^2
            = \\Big(\\sum_i P_{g_i}\\Big)^{-1} \\sum_i P_{g_i} r_i,

which needs items in at least two directions (``Σ P`` is then invertible). This is the moment
estimate of the via-point that :class:`~ppl_ige.planning.tasks.via.ViaOffsetReachTask` plans
through at half the movement; timing plays no part (the half-way point is found in space).
Its interval is the basic bootstrap over recordings.
"""

from __future__ import annotations

import numpy as np

__all__ = ["half_way_offsets", "mid_path_offset", "MidPathOffset"]


def half_way_offsets(demos, targets, scene):
    """Per demonstration ``(r (3,), ĝ (3,))``: where the hand is, from the start, when it has come
    half way along the line to its item, and the line's direction; None for a reach that never
    gets half way (it is then left out).

    :param demos: :class:`~.person_data.Demonstration` s (``observed`` in metres, ``item``).
    :param targets: (K, 3) the items, metres.
    :param scene: the :class:`~.person_scene.PersonScene` that places each recording's start.
    """
    out = []
    for d in demos:
        y = np.asarray(d.observed, dtype=float)
        s = np.asarray(scene.placed(y).start)
        line = np.asarray(targets[d.item], dtype=float) - s
        length = float(np.linalg.norm(line))
        if length < 1e-6:
            out.append(None)
            continue
        g = line / length
        seen = y[np.isfinite(y).all(-1)]
        lam = (seen - s) @ g / length
        k = np.flatnonzero(lam >= 0.5)
        if len(k) == 0:
            out.append(None)
            continue
        k = int(k[0])
        if k == 0:
            r = seen[0] - s
        else:
            w = (0.5 - lam[k - 1]) / (lam[k] - lam[k - 1])
            r = seen[k - 1] + w * (seen[k] - seen[k - 1]) - s
        out.append((r, g))
    return out


def _solve(pairs, weights=None) -> np.ndarray:
    A, b = np.zeros((3, 3)), np.zeros(3)
    for i, (r, g) in enumerate(pairs):
        w = 1.0 if weights is None else weights[i]
        P = np.eye(3) - np.outer(g, g)
        A += w * P
        b += w * (P @ r)
    if np.linalg.cond(A) > 1e8:
        raise ValueError("the mid-path offset needs reaches to items in at least two directions")
    return np.linalg.solve(A, b)


class MidPathOffset:
    """The estimate ``value`` (3,) metres, its 90 % basic bootstrap ``interval`` (2, 3) and the
    reaches ``used`` and ``left_out`` (never half way)."""

    def __init__(self, value, interval, used: int, left_out: int):
        self.value, self.interval, self.used, self.left_out = value, interval, used, left_out


def mid_path_offset(demos, targets, scene, bootstrap: int = 200, seed: int = 0) -> MidPathOffset:
    """``L̂`` (module docstring) from labelled reaches, with a basic bootstrap over recordings.

    :raises ValueError: fewer than two usable reaches, or all toward one direction.
    """
    found = half_way_offsets(demos, targets, scene)
    pairs = [p for p in found if p is not None]
    if len(pairs) < 2:
        raise ValueError(
            f"the mid-path offset needs at least two reaches that get half way, got {len(pairs)}"
        )
    value = _solve(pairs)
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(bootstrap):
        w = np.bincount(rng.integers(0, len(pairs), len(pairs)), minlength=len(pairs))
        try:
            draws.append(_solve(pairs, w))
        except ValueError:  # a resample with one direction only: it says nothing of L
            continue
    if draws:
        lo, hi = np.quantile(np.array(draws), [0.05, 0.95], axis=0)
        interval = np.stack([2 * value - hi, 2 * value - lo])
    else:
        interval = np.stack([value, value])
    return MidPathOffset(value, interval, len(pairs), len(found) - len(pairs))
