"""Fit a person's reaching model to labelled demonstrations: ``ppl-ige fit reach``'s engine.

The free parameters of :class:`~.person_scene.PersonScene` and why each is fitted:

- ``observation_noise`` (metres): how far the tracker's reading strays from the hand. Too
  small and the posterior jumps on every tracking wobble (confident and wrong); too large and
  it waits for the hand to arrive.
- ``control_noise`` (fraction of the peak force): how far a person strays from the plan
  (curved paths, corrections). It sets how much a deviation from an item's plan counts
  against that item.
- ``hand.damping`` (N s/m): the shape of the velocity profile (high viscosity gives a flat,
  trapezoidal profile; low, a bell); a grid of three values.
- ``effort``: the cost's effort-accuracy trade-off (``ReachTask.control_weight`` against
  the position weight 100); a grid of three values.
- ``path_bend`` (shares of a reach's length, in each reach's own frame; or ``path_offset``,
  metres in the recording's frame, with ``path_frame="world"``) and ``path_offset_weight``: how
  the person's hand paths curve (the hand lifts and swings out before it comes down on an item).
  The bend is the moment estimate of :mod:`.person_path` (where the hand is off the straight
  line half way along it, from the demonstrations alone, before anything else is fitted); its
  weight, how firmly each plan is held to it, is a grid of three values like the shapes below.
- ``fitts`` ``a``, ``b``, ``log_std``: the duration prior (Fitts' law and its spread), the
  timing the model expects before the hand shows it; sampled by NUTS
  (:func:`ppl_ige.goals.timing.fit.fit_duration_prior`).

The objective is the marginal likelihood of each demonstration under its labelled item, the
onset and duration enumerated (:mod:`ppl_ige.goals.timing.fit`). Noise and shape enter the
plans and the filter, which are computed per recording, so they are fitted by profile
likelihood on grids (coordinate ascent: noise, then damping, then effort, on a subset of
``search_recordings`` recordings; then the noise again on a finer grid over every
recording, refined by a parabola in log scale; the path offset's weight is a shape), with
intervals from a bootstrap over recordings (the basic bootstrap interval, which corrects the
percentile interval's bias); the duration prior, given the others, by NUTS over every recording.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from .person_likelihood import (
    SHAPES,
    log_marginal_totals,
    mean_log_marginal,
    prior_terms,
    recording_tables,
    shape_of,
)
from .person_scene import PersonScene

__all__ = ["fit_person", "PersonFit", "recording_tables", "SHAPES"]

SIGMA_GRID = (0.0025, 0.005, 0.01, 0.02, 0.04)
CONTROL_GRID = (0.01, 0.03, 0.1, 0.3)
DAMPING_GRID = (1.0, 3.0, 10.0)
SHAPE_STEP = 3.0
"""The factor by which a shape grid (damping, effort) grows past an edge that is its best point."""
MAX_SHAPE_EXTENSIONS = 4
EFFORT_GRID = (0.1, 1.0, 10.0)
VIA_WEIGHT_GRID = (10.0, 100.0, 1000.0)
FINE_STEPS = np.array([0.7, 1.0, 1.4])
"""The finer noise grid over every recording: the search's best values times these."""
MAX_RECENTRES = 6
"""How often the finer grid moves to its best edge point before the fit takes what it has (each
move computes only the grid's new cells: plans and tables are memoized)."""


def _parabola_argmax(values, grid) -> float:
    """The maximum of a 1-D profile on a log grid, refined by the parabola through the best point
    and its neighbours (the grid point itself at an edge)."""
    x = np.log(np.asarray(grid, dtype=float))
    i = int(np.argmax(values))
    if i == 0 or i == len(values) - 1:
        return float(grid[i])
    y0, y1, y2 = values[i - 1], values[i], values[i + 1]
    denom = y0 - 2 * y1 + y2
    if denom >= 0:
        return float(grid[i])
    h = x[i] - x[i - 1]
    shift = 0.5 * h * (y0 - y2) / denom
    return float(np.exp(x[i] + np.clip(shift, -h, h)))


def _noise_estimate(per_recording, sigmas, controls, weights=None):
    """(σ, c): the profile maximum of Σ_r w_r log p(y_r) over the (S, C, R) grid, each refined
    by a parabola along its axis through the best grid point."""
    w = np.ones(per_recording.shape[-1]) if weights is None else weights
    total = per_recording @ w
    i, j = np.unravel_index(int(np.argmax(total)), total.shape)
    return _parabola_argmax(total[:, j], sigmas), _parabola_argmax(total[i, :], controls)


def _centred_noise_grid(base, demos, shape, sigma, control, fitts, memo, progress):
    """The finer noise grid (``sigma``, ``control`` times :data:`FINE_STEPS`) over every recording,
    moved to its best point while that is at an edge, at most :data:`MAX_RECENTRES` times.

    :returns: ``(sigmas, controls, tables, distances, at_edge)``; ``at_edge`` (2,) bool: the best
        point still on the grid's edge along that axis (the search stopped short: its interval
        is then the grid's, not the data's).
    """
    for _ in range(MAX_RECENTRES + 1):
        fine_s, fine_c = tuple(sigma * FINE_STEPS), tuple(control * FINE_STEPS)
        tab, dist = recording_tables(base, demos, shape, fine_s, fine_c, progress, "all recordings", memo)
        tot, _ = log_marginal_totals(base, tab, dist, fitts)
        i, j = np.unravel_index(int(np.argmax(tot)), tot.shape)
        if i == 1 and j == 1:
            break
        sigma, control = fine_s[i], fine_c[j]
    return fine_s, fine_c, tab, dist, np.array([i != 1, j != 1])


@dataclass
class PersonFit:
    """What :func:`fit_person` found.

    :param scene: the fitted scene (every fitted value set), its ``fit`` record filled in.
    :param record: ``fit``'s record: per parameter ``{"value", "interval", "unit", "method"}``,
        the grids' profiles, the log marginal likelihoods, the recordings used and skipped.
    """

    scene: PersonScene
    record: dict


# 162 lines, with a reason: the fit is six stages in order (module docstring), each reading the grids,
# the search subset, the likelihood memo and the previous stage's values; the stages that stand alone
# are functions already (recording_tables, _centred_noise_grid, _noise_estimate, fit_duration_prior),
# and what is left is their sequence and the record that names every choice. Split further, each
# piece would take and return most of the others' state. Worth splitting with a stage object.
def fit_person(
    base: PersonScene,
    demos,
    skipped=(),
    *,
    method: str = "nuts",
    search_recordings: int = 40,
    bootstrap: int = 200,
    samples: int = 300,
    warmup: int = 300,
    chains: int = 2,
    seed: int = 0,
    progress: bool = True,
    sigmas=SIGMA_GRID,
    controls=CONTROL_GRID,
    dampings=DAMPING_GRID,
    efforts=EFFORT_GRID,
    via_weights=VIA_WEIGHT_GRID,
    curved: bool = True,
    path_frame: str = "reach",
) -> PersonFit:
    """Fit ``base``'s free parameters to labelled demonstrations (module docstring).

    :param base: the scene before the fit (items, rate, units, up; its values are the start).
    :param demos: :class:`~.person_data.Demonstration` s; ``skipped``: the rows left out, recorded.
    :param method: the duration prior's fit: ``"nuts"`` or ``"map"`` (SVI with a point guide).
    :param search_recordings: recordings (drawn with ``seed``) for the shape grid search.
    :param bootstrap: resamples of the recordings for the intervals of the noise and the offset.
    :param curved: estimate the path's via-point (False: keep ``base``'s, e.g. none, the
        straight-reach lesion; its weight is then not searched).
    :param path_frame: ``"reach"``: the via-point as ``path_bend`` in each reach's frame
        (:func:`.person_path.mid_path_bend`); ``"world"``: as ``path_offset`` in the recording's
        frame (:func:`.person_path.mid_path_offset`, the fit before 24 Dec 2026).
    """
    from tqdm import tqdm

    from ppl_ige.goals.timing.fit import fit_duration_prior

    from .person_path import mid_path_bend, mid_path_offset

    if path_frame not in ("reach", "world"):
        raise ValueError(f"fit_person: path_frame must be 'reach' or 'world', got {path_frame!r}")
    t_start, cpu_start = time.perf_counter(), time.process_time()
    demos = list(demos)
    rng = np.random.default_rng(seed)
    subset = [
        demos[i] for i in sorted(rng.choice(len(demos), min(search_recordings, len(demos)), replace=False))
    ]
    fitts = dict(base.fitts)
    stages = tqdm(total=6, desc="fit reach", disable=not progress, unit="stage")
    profiles, memo, fitted_values = {}, {}, {}

    # 0. the path's via-point, by moments, from the demonstrations alone
    offset, via_key = None, "path_bend" if path_frame == "reach" else "path_offset"
    if curved:
        estimate = mid_path_bend if path_frame == "reach" else mid_path_offset
        offset = estimate(demos, base.targets, base, bootstrap=bootstrap, seed=seed)
        base = dataclasses.replace(base.straight(), **{via_key: tuple(offset.value)})
    stages.update()
    shape = shape_of(base)
    # 1. noise at the base shape (subset)
    tab, dist = recording_tables(base, subset, shape, sigmas, controls, progress, "noise grid", memo)
    tot, _ = log_marginal_totals(base, tab, dist, fitts)
    i, j = np.unravel_index(int(np.argmax(tot)), tot.shape)
    sigma, control = sigmas[i], controls[j]
    profiles["noise_search"] = {"sigmas_m": list(sigmas), "controls": list(controls),
                                "log_marginal": tot.tolist()}
    stages.update()
    # 2-3. each shape in turn at that noise (subset); the grid grows past an edge that is its best point
    shape_edges = {}
    grids = {"damping": dampings, "effort": efforts, "path_offset_weight": via_weights if curved else None}
    for name in SHAPES:
        if grids[name] is None:
            continue
        grid = list(grids[name])

        def profile(v):
            tb, ds = recording_tables(base, subset, {**shape, name: v}, (sigma,), (control,), progress,
                                      f"{name} {v:g}", memo)
            return float(log_marginal_totals(base, tb, ds, fitts)[0][0, 0])

        vals = [profile(v) for v in grid]
        for _ in range(MAX_SHAPE_EXTENSIONS):
            k = int(np.argmax(vals))
            if 0 < k < len(grid) - 1:
                break
            v = grid[k] * SHAPE_STEP if k else grid[0] / SHAPE_STEP
            grid.insert(len(grid) if k else 0, v)
            vals.insert(len(vals) if k else 0, profile(v))
        k = int(np.argmax(vals))
        shape_edges[name] = k in (0, len(grid) - 1)
        shape[name] = grid[k]
        profiles[name] = {"grid": list(grid), "log_marginal": vals}
    stages.update()
    # 4. noise on every recording, finer grid around the best, at the chosen shape
    fine_s, fine_c, tab, dist, _ = _centred_noise_grid(base, demos, shape, sigma, control, fitts, memo,
                                                       progress)
    i, j = np.unravel_index(int(np.argmax(log_marginal_totals(base, tab, dist, fitts)[0])),
                            (len(fine_s), len(fine_c)))
    stages.update()
    # 5. the duration prior by NUTS at the best noise grid point, then the noise again at its mean
    _, olp, dur_s = prior_terms(base, dist, fitts)
    prior_fit = fit_duration_prior(tab[:, i, j], dist, dur_s, olp, fitts["width"], method=method,
                                   num_samples=samples, warmup=warmup, chains=chains, seed=seed,
                                   progress=progress)
    summary = prior_fit.summary()
    summary.pop("mt_centre", None)
    fitted_fitts = {"a": summary["a"]["mean"], "b": summary["b"]["mean"], "width": fitts["width"],
                    "log_std": summary["log_std"]["mean"]}
    # the noise again, at the fitted duration prior (the grid moves if its best is now at an edge)
    fine_s, fine_c, tab, dist, at_edge = _centred_noise_grid(
        base, demos, shape, fine_s[i], fine_c[j], fitted_fitts, memo, progress)
    tot, per = log_marginal_totals(base, tab, dist, fitted_fitts)  # (S, C), (S, C, R)
    sigma, control = _noise_estimate(per, fine_s, fine_c)
    boot = np.array([
        _noise_estimate(per, fine_s, fine_c, np.bincount(rng.integers(0, len(demos), len(demos)),
                                                         minlength=len(demos)))
        for _ in range(bootstrap)
    ])
    stages.update()
    stages.close()

    def basic(estimate, draws):
        lo, hi = np.quantile(np.log(draws), [0.05, 0.95])
        return [float(np.exp(2 * np.log(estimate) - hi)), float(np.exp(2 * np.log(estimate) - lo))]

    fitted = dataclasses.replace(
        base, start=None, observation_noise=float(sigma), control_noise=float(control),
        hand=dataclasses.replace(base.hand, damping=float(shape["damping"])), effort=float(shape["effort"]),
        path_offset_weight=float(shape["path_offset_weight"]), fitts=fitted_fitts,
    )
    before = mean_log_marginal(base.straight() if curved else base, subset,
                                  progress, memo)
    after = mean_log_marginal(fitted, subset, progress, memo)
    units = {"damping": "N s/m", "effort": "control weight", "path_offset_weight": "via-point weight"}
    for name in profiles:
        if name in units:
            fitted_values[name] = {"value": float(shape[name]), "grid": profiles[name]["grid"],
                                   "unit": units[name], "at_grid_edge": shape_edges[name]}
    if offset is not None:
        fitted_values[via_key] = {"value": offset.value.tolist(), "interval": offset.interval.tolist(),
                                  "unit": "m" if via_key == "path_offset" else "share of the reach's length",
                                  "reaches": offset.used, "left_out": offset.left_out}
    record = {
        "method": {
            "noise": "profile likelihood, parabola in log scale; basic bootstrap over recordings",
            "shape": "profile likelihood on a grid (subset)",
            via_key: "moments: the offset across the line half way along it"
                     + (", in each reach's frame" if via_key == "path_bend" else "") + "; basic bootstrap",
            "duration_prior": prior_fit.method,
        },
        "parameters": {
            "observation_noise": {"value": float(sigma), "interval": basic(sigma, boot[:, 0]), "unit": "m",
                                  "at_grid_edge": bool(at_edge[0])},
            "control_noise": {"value": float(control), "interval": basic(control, boot[:, 1]),
                              "unit": "fraction of the peak force", "at_grid_edge": bool(at_edge[1])},
            **fitted_values,
            **{
                f"fitts_{k}": {"value": summary[k]["mean"], "interval": summary[k]["interval"], "unit": u}
                for k, u in (("a", "s"), ("b", "s/bit"), ("log_std", "log s"))
            },
        },
        "interval_level": 0.9,
        "diagnostics": prior_fit.diagnostics,
        "profiles": profiles,
        "log_marginal_per_recording": {"before": before, "after": after, "recordings": len(subset),
                                       "on": "the search subset (train)"},
        "recordings": {"used": len(demos), "search_subset": len(subset), "skipped": list(skipped)},
        "seconds": time.perf_counter() - t_start,
        "cpu_seconds": time.process_time() - cpu_start,
    }
    return PersonFit(dataclasses.replace(fitted, fit=record), record)
