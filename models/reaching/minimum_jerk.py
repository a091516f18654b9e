"""Minimum-jerk reaches: how people's reaching hands move, independent of the model's planner.

Flash & Hogan (1985): a hand moving from ``p0`` to ``g`` in ``T`` seconds follows

    p(t) = p0 + (g - p0) (10 τ³ - 15 τ⁴ + 6 τ⁵),   τ = (t - onset) / T  clipped to [0, 1],

at rest before its onset and on the target after it arrives. These recordings test the
reaching model against movements it did not generate (its plans come from iLQG on the arm).
"""

from __future__ import annotations

import numpy as np

__all__ = ["minimum_jerk_path", "minimum_jerk_reach"]


def minimum_jerk_path(start, target, duration_s: float, onset_s: float, frames: int, dt: float) -> np.ndarray:
    """The noiseless hand positions of a minimum-jerk reach at frames ``0 .. frames-1``.

    :param start: (3,) the hand at rest; ``target``: (3,) where it ends.
    :param duration_s: the movement time T (> 0); ``onset_s``: the rest before it (>= 0).
    :param frames: number of frames; ``dt``: seconds per frame.
    :returns: (frames, 3).
    """
    if not (duration_s > 0 and onset_s >= 0 and dt > 0 and frames >= 1):
        raise ValueError("minimum_jerk_path: needs duration_s > 0, onset_s >= 0, dt > 0, frames >= 1")
    start, target = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    tau = np.clip((np.arange(frames) * dt - onset_s) / duration_s, 0.0, 1.0)[:, None]
    return start + (target - start) * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)


def minimum_jerk_reach(
    start, target, duration_s: float, onset_s: float, hold_s: float, dt: float, noise_std: float, seed
) -> tuple[np.ndarray, int]:
    """A recorded minimum-jerk reach: rest, move, hold the target ``hold_s`` seconds, seen with
    Gaussian noise of ``noise_std`` metres on each coordinate.

    :returns: the observations (frames, 3) and the frame at which the hand arrives
        (``round((onset_s + duration_s) / dt)``).
    """
    arrival = int(round((onset_s + duration_s) / dt))
    frames = arrival + int(round(hold_s / dt)) + 1
    path = minimum_jerk_path(start, target, duration_s, onset_s, frames, dt)
    rng = np.random.default_rng(seed)
    return path + noise_std * rng.standard_normal(path.shape), arrival
