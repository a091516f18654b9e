"""Scoring recordings on a worker: the scene rebuilt from its description, the plans shared.

A scene crosses process boundaries as its JSON dict (``to_dict``; a MuJoCo model holds
thread-local state that does not pickle), rebuilt once per worker process
(:func:`scene_from_description`). Its plans are one :class:`~ppl_ige.parallel.Shared`
value per run (:func:`plan_store`): the ``ige.handlers.cache`` store holding the plans to
every goal and the EKF's observation-independent precomputation, keyed by the same
fingerprints, so :func:`score_recording` under ``cache(store=...)`` finds them (hits, never
misses) on any worker. Each recording is read on the worker (the files must be readable at
the same path there: a shared file system on a cluster).
"""

from __future__ import annotations

import functools
import importlib
import json

import numpy as np

__all__ = ["SCENE_CLASSES", "scene_description", "scene_from_description", "plan_store", "score_recording",
           "observation_columns"]

SCENE_CLASSES = {
    "reach": "ppl_ige.models.reaching.scene:ReachingScene",
    "reach-mjcf": "ppl_ige.models.reaching.mjcf_scene:MjcfScene",
    "reach-person": "ppl_ige.models.reaching.person_scene:PersonScene",
    "park": "ppl_ige.models.parking.scene:ParkingScene",
}
"""The scene classes a batch scores, by the name that describes them."""

def scene_description(kind: str, scene) -> tuple[str, str]:
    """``(kind, JSON text)``: what rebuilds ``scene`` in another process."""
    if kind not in SCENE_CLASSES:
        raise ValueError(f"unknown scene kind {kind!r}; known: {sorted(SCENE_CLASSES)}")
    return kind, json.dumps(scene.to_dict(), sort_keys=True)


@functools.lru_cache(maxsize=8)
def scene_from_description(description: tuple[str, str]):
    """The scene of :func:`scene_description` with its body and sensor built, once per process
    for the last 8 scenes asked for (a worker scores many recordings of one scene)."""
    kind, text = description
    module, name = SCENE_CLASSES[kind].split(":")
    scene = getattr(importlib.import_module(module), name).from_dict(json.loads(text))
    if kind not in PLACED_KINDS:
        _ = scene.body, scene.sensor
    return scene


def observation_columns(scene) -> tuple[str, ...]:
    """The header of a recording: ``x,y,z`` for one tracked site (as ``reach --observations``),
    ``<site>_x,<site>_y,<site>_z`` for each of several (the car's ``centre`` and ``front``)."""
    sites = tuple(scene.sensor.sites)
    if len(sites) == 1:
        return ("x", "y", "z")
    return tuple(f"{s}_{a}" for s in sites for a in "xyz")


TIMED_KINDS = ("reach", "reach-mjcf", "reach-person", "park")
"""The scene kinds with a timed model (``timing_grid``): every one."""
PLACED_KINDS = ("reach-person",)
"""The scene kinds placed from each recording (a person's: the start is where the hand rests
first), whose plans are each recording's own, so a run shares none."""


def plan_store(description: tuple[str, str], timing: str | None = None) -> dict:
    """The cache store of a scene's plans to every goal and their EKF precomputation; with
    ``timing`` (``"free"`` or ``"fixed"``, the scene kinds of :data:`TIMED_KINDS`), the timed
    model's plans instead, ``{"timed": TimedPlans}``, without the filter's tables: those are
    built where the plans are used, once per process, by the first :func:`score_recording`
    (0.3 s for the built-in scene's 672 hypotheses at 251 frames, against 111 MB to pickle and
    send to every worker; the plans alone are 20 MB).

    The precomputation (the filter's gains and predicted covariances, independent of what is
    observed) is made by scoring one frame at the start pose, or by building the timed tables;
    every recording of the scene then reuses it.

    :returns: a dict for ``ige.handlers.cache(store=...)``.
    """
    import torch

    import ppl_ige as ige
    from ppl_ige.goals import enumerated_posterior, plan_all_goals

    if description[0] in PLACED_KINDS:
        return {}
    scene = scene_from_description(description)
    if timing is not None:
        from ppl_ige.goals.timing import plan_timed

        with ige.handlers.cache():
            timed = plan_timed(scene, scene.timing_grid())
        return {"timed": timed}
    with ige.handlers.cache() as c:
        plans = plan_all_goals(scene)
        start = scene.sensor.observe(torch.as_tensor(np.asarray(plans.states)[0, :1]))      # (1, m)
        enumerated_posterior(scene, start.numpy().astype(np.float64))
    return c.store


def score_recording(description: tuple[str, str], path: str, plans: dict, *, seed: int,
                    method: str = "enumerate", particles: int = 20000, timing: str | None = None) -> dict:
    """``P(goal | frames 0..t)`` of one recorded CSV.

    :param description: the scene (:func:`scene_description`).
    :param path: the recording: a header of :func:`observation_columns`, one row per frame.
    :param plans: the run's :func:`plan_store` (this process's copy; the EKF's entries a
        method adds are kept for the next recording).
    :param seed: the item's seed (importance sampling and SMC).
    :param timing: None (the scene's fixed plans), or ``"free"``/``"fixed"``: the timed model or
        its lesion, on ``plans``' timed plans (:func:`plan_store` with the same ``timing``); a
        recording may then run to 2.5 s.
    :returns: ``{"probs": (n, K) float64, "frames_seen": int, "cache": the cache's counts by
        type}`` (a plan computed here, not read from ``plans``, shows as a miss; with ``timing``,
        ``{"timed_tables": {"built": n}}``: 1 for the first recording a process scores, which
        builds the filter's tables for the longest recording, 0 after).
    :raises ppl_ige.models.common.cli_support.CliError: a file that cannot be read as a recording of
        the scene.
    """
    import ppl_ige as ige

    from ..common.goal_command import (
        max_recording_frames,
        posterior_by_method,
        read_frames_csv,
        recording_limit,
        timed_posterior_by_method,
    )
    from ..reaching.records import check_reach_distance

    scene = scene_from_description(description)
    if description[0] in PLACED_KINDS:
        return _score_placed(scene, path, seed=seed, method=method, particles=particles,
                             timing=timing or "free")
    if timing is not None:
        if "timed" not in plans:
            raise ValueError("score_recording: timing needs the timed plans "
                             "(plan_store(description, timing))")
        observed = read_frames_csv(path, observation_columns(scene), max_recording_frames(scene),
                                   option="recording", limit=recording_limit(scene))
    else:
        observed = read_frames_csv(path, observation_columns(scene), scene.frames, option="recording")
    if description[0] == "reach":
        check_reach_distance(scene, observed, "recording")
    if timing is not None:
        timed = plans["timed"]
        before = timed.table_builds
        timed.tables(scene.sensor, scene.motion_noise, max_recording_frames(scene))   # once per process
        post = timed_posterior_by_method(scene, observed, timed, timing, method, particles, seed)
        probs = post.step_probs(scene.goal_name).numpy().astype(np.float64)
        return {"probs": probs / probs.sum(-1, keepdims=True),
                "frames_seen": int(np.isfinite(observed).all(-1).sum()),
                "cache": {"timed_tables": {"built": timed.table_builds - before}}}
    with ige.handlers.cache(store=plans) as c:
        probs = posterior_by_method(scene, observed, method, particles, seed).numpy().astype(np.float64)
    return {"probs": probs / probs.sum(-1, keepdims=True),
            "frames_seen": int(np.isfinite(observed).all(-1).sum()), "cache": c.counts}


def _score_placed(scene, path: str, *, seed: int, method: str, particles: int, timing: str) -> dict:
    """:func:`score_recording` for a scene placed on each recording (a person's): read the
    recording in the scene's units, place the scene, plan and infer as ``reach`` does."""
    from ..common.goal_command import timed_plan_and_infer
    from ..reaching.person_command import read_person_recording

    observed = read_person_recording(scene, path, option="recording")
    placed = scene.placed(observed)
    result = timed_plan_and_infer(placed, observed, None, seed, method, particles, timing,
                                  allow_unreachable=True)
    return {"probs": result["probs"], "frames_seen": int(np.isfinite(observed).all(-1).sum()),
            "cache": {"plans": {"per recording": 1}}}
