"""What the ``reach`` commands share (the built-in arm's, a user's model's, a person's): the
``reach --json`` record and the check that observed positions are a reach of the scene.

A module of its own so that :mod:`ppl_ige.models.reaching.command` and the modules it
dispatches to (:mod:`ppl_ige.models.reaching.mjcf_command`,
:mod:`ppl_ige.models.reaching.person_command`, ``batch reach``'s recordings) all import it and
none imports another back.
"""

from __future__ import annotations

from ..common.cli_support import CliError

__all__ = ["MAX_REACH_M", "check_reach_distance", "reach_record"]

MAX_REACH_M = 2.0
"""Observed hand positions farther than this (in any coordinate) from the hand's start are not a
reach of this scene."""


def reach_record(scene, hand_start, probs, target, timing, timing_summary=None) -> dict:
    """The ``reach --json`` object: targets, hand_start, dt, frames, observed_frames,
    true_target, posterior (one row per observed frame), timing (the posterior over the reach's
    duration and onset, where the model has one) and timing_s."""
    record = {
        "targets": scene.targets.tolist(),
        "hand_start": [float(v) for v in hand_start],
        "dt": float(scene.body.dt),
        "frames": int(scene.frames),
        "observed_frames": int(len(probs)),
        "true_target": target,
        "posterior": [[float(p) for p in row] for row in probs],
        "timing_s": timing,
    }
    if timing_summary is not None:
        record["timing"] = timing_summary
    return record


def check_reach_distance(scene, observed, option: str = "--observations") -> None:
    """Refuse observed hand positions farther than :data:`MAX_REACH_M` from the hand's start
    (a file in millimetres, or in another frame), as a :class:`CliError` naming ``option``."""
    import numpy as np

    seen = observed[np.isfinite(observed).all(-1)]
    far = np.abs(seen - scene.hand_start()).max()
    if far > MAX_REACH_M:
        raise CliError(f"{option}: a hand position {far:.3g} m from the hand's start; the file "
                       "must hold metres in the scene's frame (millimetres, or another frame?)")
