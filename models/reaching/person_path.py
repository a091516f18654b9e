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

**In each reach's frame** (``PersonScene.path_bend``): with ``û_i`` the up direction across
reach ``i``'s line and ``ŝ_i = ĝ_i × û_i``, the offset is ``d_i (b_up û_i + b_side ŝ_i)``, the same
shape at every length and direction; its least-squares fit to the projected offsets is

.. math::

    \\hat b_{up} = \\frac{\\sum_i d_i\\, r_i \\cdot \\hat u_i}{\\sum_i d_i^2},\\qquad
    \\hat b_{side} = \\frac{\\sum_i d_i\\, r_i \\cdot \\hat s_i}{\\sum_i d_i^2}.

On actor A's 260 ``train`` reaches of the human-reaching data (``benchmarks/bench_person_paths.py``),
predicting each item's half-way points from the reaches to the other five, the offset of the
camera's frame misses by 3.8 cm (RMS over reaches), the bend by 2.1 cm. An affine bend (an
intercept besides the share of the length: 4 numbers) does better by that criterion, 1.9 cm,
but its up part is negative below 17 cm (the hand dipping under the straight line, on the
shortest of these reaches, 14.6 cm); the two-number bend, the same shape at every length (Morasso
1981), was taken against the criterion for that reason.
"""

from __future__ import annotations

import numpy as np

__all__ = ["half_way_offsets", "mid_path_offset", "mid_path_bend", "MidPathOffset", "reach_frame"]


def half_way_offsets(demos, targets, scene):
    """Per demonstration ``(r (3,), ĝ (3,), d)``: where the hand is, from the start, when it has
    come half way along the line to its item, the line's direction and its length (metres); None
    for a reach that never gets half way (it is then left out).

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
        out.append((r, g, length))
    return out


def _solve(pairs, weights=None) -> np.ndarray:
    A, b = np.zeros((3, 3)), np.zeros(3)
    for i, (r, g, _) in enumerate(pairs):
        w = 1.0 if weights is None else weights[i]
        P = np.eye(3) - np.outer(g, g)
        A += w * P
        b += w * (P @ r)
    if np.linalg.cond(A) > 1e8:
        raise ValueError("the mid-path offset needs reaches to items in at least two directions")
    return np.linalg.solve(A, b)


def reach_frame(g, up):
    """``(û, ŝ)`` (3,) each: the unit up direction across a reach's line ``g`` (unit, (3,)) and its
    side ``ĝ × û``; zeros when ``up`` is along the line."""
    u = np.asarray(up, dtype=float) - (np.asarray(up, dtype=float) @ g) * g
    n = float(np.linalg.norm(u))
    if n < 1e-9:
        return np.zeros(3), np.zeros(3)
    u = u / n
    return u, np.cross(g, u)


def _solve_bend(rows, weights=None) -> np.ndarray:
    w = np.ones(len(rows)) if weights is None else np.asarray(weights, dtype=float)
    d = np.array([row[0] for row in rows])
    proj = np.array([row[1] for row in rows])  # (R, 2): r·û, r·ŝ
    den = float(np.sum(w * d**2))
    if den <= 0:
        raise ValueError("the path's bend needs at least one reach of non-zero length")
    return (w * d) @ proj / den


def _basic_interval(value, solve, n, bootstrap, seed):
    """The 90 % basic bootstrap interval (2, p) of ``solve(weights)`` over ``n`` recordings."""
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(bootstrap):
        w = np.bincount(rng.integers(0, n, n), minlength=n)
        try:
            draws.append(solve(w))
        except ValueError:  # a resample that does not determine the estimate
            continue
    if not draws:
        return np.stack([value, value])
    lo, hi = np.quantile(np.array(draws), [0.05, 0.95], axis=0)
    return np.stack([2 * value - hi, 2 * value - lo])


class MidPathOffset:
    """The estimate ``value`` ((3,) metres; (2,) shares of the length for the bend), its 90 % basic
    bootstrap ``interval`` (2, 3) or (2, 2) and the reaches ``used`` and ``left_out`` (never half way)."""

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
    interval = _basic_interval(value, lambda w: _solve(pairs, w), len(pairs), bootstrap, seed)
    return MidPathOffset(value, interval, len(pairs), len(found) - len(pairs))


def mid_path_bend(demos, targets, scene, bootstrap: int = 200, seed: int = 0) -> MidPathOffset:
    """``(b̂_up, b̂_side)`` (module docstring, in each reach's frame, ``scene.up`` the up direction)
    from labelled reaches, with a basic bootstrap over recordings.

    :raises ValueError: fewer than two reaches that get half way.
    """
    found = half_way_offsets(demos, targets, scene)
    rows = []
    for r, g, length in (p for p in found if p is not None):
        u, side = reach_frame(g, scene.up)
        rows.append((length, (r @ u, r @ side)))
    if len(rows) < 2:
        raise ValueError(f"the path's bend needs at least two reaches that get half way, got {len(rows)}")
    value = _solve_bend(rows)
    interval = _basic_interval(value, lambda w: _solve_bend(rows, w), len(rows), bootstrap, seed)
    return MidPathOffset(value, interval, len(rows), len(found) - len(rows))
