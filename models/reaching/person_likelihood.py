"""The likelihood of a person's labelled demonstrations on grids of the model's values: what
:mod:`.person_fit` maximizes.

Each demonstration is read by the one-item scene of its labelled item (placed on the recording),
planned at every duration of the timed grid (:func:`ppl_ige.goals.timing.plan_timed`), and its
filter's log-likelihood table over (duration, onset) is computed at every observation and motion
noise of a grid (:func:`ppl_ige.goals.timing.fit.goal_timing_table`); the log marginal likelihood
sums the table over the duration prior (Fitts' law) and the onset prior
(:func:`ppl_ige.goals.timing.fit.log_marginals`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .person_scene import PersonScene

__all__ = ["SHAPES", "recording_tables", "log_marginal_totals", "mean_log_marginal", "prior_terms",
           "shape_of", "one_item_scene"]

SHAPES = ("damping", "effort", "path_offset_weight")
"""The shape parameters, searched on grids in this order."""


def shape_of(scene: PersonScene) -> dict:
    return {"damping": scene.hand.damping, "effort": scene.effort,
            "path_offset_weight": scene.path_offset_weight}


def one_item_scene(base: PersonScene, demo, shape: dict) -> PersonScene:
    """The one-item scene of a demonstration: placed on it, its labelled item the only goal."""
    placed = base.placed(demo.observed)
    return dataclasses.replace(
        placed,
        targets=base.targets[demo.item : demo.item + 1],
        target_names=None,
        hand=dataclasses.replace(base.hand, damping=float(shape["damping"])),
        effort=float(shape["effort"]),
        path_offset_weight=float(shape["path_offset_weight"]),
    )


def recording_tables(
    base: PersonScene,
    demos,
    shape: dict,
    sigmas,
    controls,
    progress: bool = False,
    desc: str = "recordings",
    memo: dict | None = None,
):
    """Each demonstration's log-likelihood tables under its labelled item.

    :param shape: ``{"damping", "effort", "path_offset_weight"}`` (:data:`SHAPES`).
    :param memo: a dict kept across calls of one fit: each recording's plans (per shape) and
        tables (per noise) are computed once, however often a grid asks for them.
    :returns: ``(tables, distances)``: (R, len(sigmas), len(controls), J, O) float64 and (R,)
        the item's distance from the start, metres.
    """
    from tqdm import tqdm

    import ppl_ige as ige
    from ppl_ige.distributions import MotionNoise, Sensor
    from ppl_ige.goals.timing import plan_timed
    from ppl_ige.goals.timing.fit import goal_timing_table

    memo = {} if memo is None else memo
    out, dist = [], []
    with ige.handlers.cache():
        for r, demo in enumerate(tqdm(demos, desc=desc, disable=not progress, unit="rec", leave=False)):
            key = (demo.file, demo.line, base.path_offset, base.path_bend) + tuple(
                round(float(shape[k]), 12) for k in SHAPES)
            if key not in memo:
                scene = one_item_scene(base, demo, shape)
                memo[key] = (scene, plan_timed(scene, scene.timing_grid()))
            scene, timed = memo[key]
            t = np.empty((len(sigmas), len(controls), timed.grid.n_durations, timed.grid.n_onsets))
            for i, s in enumerate(sigmas):
                sensor = None
                for j, c in enumerate(controls):
                    cell = key + (round(float(s), 12), round(float(c), 12))
                    if cell not in memo:
                        sensor = sensor or Sensor(scene.body, ("hand",), float(s))
                        memo[cell] = goal_timing_table(
                            timed, sensor, MotionNoise(control_std=float(c)), demo.observed, 0
                        )
                    t[i, j] = memo[cell]
            timed.forget_tables()  # the filter's tables of each noise: the (J, O) sums are all that is kept
            out.append(t)
            dist.append(float(np.linalg.norm(scene.targets[0] - scene.hand_start())))
    return np.stack(out), np.asarray(dist)


def prior_terms(base: PersonScene, distances, fitts: dict):
    """``(duration_log_probs (R, J), onset_log_probs (O,), durations_s (J,))`` of ``fitts``."""
    from ppl_ige.goals.timing import FittsPrior
    from ppl_ige.goals.timing.grid import lognormal_cell_log_probs

    grid = dataclasses.replace(base, start=(0.0, 0.0, 0.0)).timing_grid()
    dur_s, _ = grid.seconds()
    mt = FittsPrior(**fitts).mean_time(distances)
    return (
        lognormal_cell_log_probs(dur_s, mt, fitts["log_std"]).numpy(),
        grid.onset_log_probs().numpy(),
        dur_s,
    )


def log_marginal_totals(base, tables, distances, fitts):
    """Σ_r log p(y_r) at every grid point of ``tables`` (..., R, J, O) -> (...,); and per recording."""
    from ppl_ige.goals.timing.fit import log_marginals

    dlp, olp, _ = prior_terms(base, distances, fitts)
    per = log_marginals(np.moveaxis(tables, 0, -3), dlp, olp)  # (..., R)
    return per.sum(-1), per


def mean_log_marginal(scene: PersonScene, subset, progress: bool, memo: dict) -> float:
    """Mean log marginal likelihood per recording of ``subset`` under ``scene``'s own values."""
    tab, dist = recording_tables(
        scene,
        subset,
        shape_of(scene),
        (scene.observation_noise,),
        (scene.control_noise,),
        progress,
        "log marginal",
        memo,
    )
    return float(log_marginal_totals(scene, tab, dist, scene.fitts)[0][0, 0]) / len(subset)
