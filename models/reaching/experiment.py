"""The report's reaching experiment: noisy reaches to every target, inferred frame by frame,
and the two-way ANOVA of the settling frame on the target's row and side.

Row and side are properties of the target, and the reaches to one target are repeated
measurements of it, so the unit of analysis is the target: :func:`anova_row_side` tests on the
16 per-target means (F(3, 11) and F(1, 11)), and :func:`mixed_row_side` fits the mixed model
with the target as grouping factor (statsmodels' MixedLM, random intercept per target; Wald
chi-square tests). The report's F(3,79) and F(1,79) treat the 80 reaches as independent units
(pseudo-replication); ``anova_row_side(..., unit="trial")`` gives that analysis, for comparison
only."""

from __future__ import annotations

from typing import TYPE_CHECKING

from tqdm import tqdm

import ppl_ige as ige
from ppl_ige.goals import (
    enumerated_posterior,
    online_posterior,
    plan_all_goals,
    settling_frame,
    synthetic_observations,
)

from .scene import N_TARGETS, ReachingScene, report_number, target_row_col

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["run_experiment", "anova_row_side", "mixed_row_side", "REPORT_ANOVA", "MODELS", "PACES", "UNITS"]

REPORT_ANOVA = {"row": {"F": 12.53, "df": (3, 79), "p": "< 0.00001"},
                "side": {"F": 4.44, "df": (1, 79), "p": "< 0.05"}}
"""The report's two-way ANOVA of the settling frame on row and side (its denominators as printed:
80 reaches taken as independent units)."""
UNITS = ("target", "trial")
"""The units of :func:`anova_row_side`: per-target means (the design's unit), or every reach
(pseudo-replicated; the report's)."""


MODELS = ("today", "free", "fixed")
"""Inference models of :func:`run_experiment`: today's (plans of the scene's frames, the EKF
from a known start), the timed model (onset and duration inferred), its fixed-timing lesion."""
PACES = ("scene", "people")
"""How :func:`run_experiment`'s reaches are made: by the scene's own plans (every reach lasts its
frames from frame 0), or at people's pace (the grid duration with the most prior mass, nearest
Fitts' law, for the target,
after a rest drawn uniformly from 0 to 0.5 s, then a 0.3 s hold)."""


def run_experiment(scene: ReachingScene, reaches_per_target: int = 5, seed: int = 0,
                   method: str = "enumerate", targets=None, progress: bool = True,
                   model: str = "today", pace: str = "scene") -> tuple[pd.DataFrame, dict]:
    """The report's experiment: noisy reaches to each target, inferred frame by frame.

    :param method: ``"enumerate"`` (Pyro's enumeration of the model) or ``"online"`` (the
        fast path); the same posteriors.
    :param model: one of :data:`MODELS`; ``pace``: one of :data:`PACES`.
    :returns: a DataFrame (one row per trial: target, row, col, side, seed, settling frame,
        final P(true), final MAP correct, frames, arrival_frame (the frame the reach ends:
        the scene's last for ``pace="scene"``), duration_s and onset_s of the reach, and
        log_evidence of the model) and the per-trial posteriors {(target, rep): (n, 16)}.
    """
    import numpy as np
    import pandas as pd

    from ppl_ige.goals.timing import (
        fixed_timing,
        plan_timed,
        timed_goal_model,
        timed_observations,
        timed_posterior,
    )
    from ppl_ige.inference import enumerate_posterior

    if method not in ("enumerate", "online"):
        raise ValueError(f"run_experiment: method must be 'enumerate' or 'online', got {method!r}")
    if model not in MODELS:
        raise ValueError(f"run_experiment: model must be one of {MODELS}, got {model!r}")
    if pace not in PACES:
        raise ValueError(f"run_experiment: pace must be one of {PACES}, got {pace!r}")
    targets = range(N_TARGETS) if targets is None else targets
    rows, posteriors = [], {}
    dt = scene.body.dt
    with ige.handlers.cache():
        plans = plan_all_goals(scene)
        timed = None
        if model != "today" or pace == "people":
            grid = scene.timing_grid()
            timed = plan_timed(scene, grid)
        trials = [(g, r) for g in targets for r in range(reaches_per_target)]
        for g, r in tqdm(trials, desc="reaches", disable=not progress):
            trial_seed = seed * 100003 + g * 101 + r
            if pace == "scene":
                y = synthetic_observations(scene, g, trial_seed, plans=plans)
                duration_s, onset_s, arrival = scene.horizon * dt, 0.0, scene.horizon
            else:
                rng = np.random.default_rng([trial_seed, 1])
                j = int(grid.duration_probs[g].argmax())            # the grid cell nearest Fitts' law
                onset = int(rng.integers(0, int(round(0.5 / dt)) + 1))
                D = grid.durations[j]
                frames = onset + D + 1 + int(round(0.3 / dt))
                y = timed_observations(scene, timed, g, j, onset, frames, trial_seed)
                duration_s, onset_s, arrival = D * dt, onset * dt, onset + D
            if model == "today":
                if len(y) > scene.frames:
                    raise ValueError(f"run_experiment: today's model reads at most {scene.frames} frames; "
                                     f"a reach at people's pace has {len(y)} (use model='free' or 'fixed')")
                probs = (enumerated_posterior(scene, y) if method == "enumerate"
                         else online_posterior(scene, y, plans)).numpy()
                log_evidence = float("nan")
            elif method == "online":
                post = timed_posterior(scene, y, timed, fixed=model == "fixed")
                probs, log_evidence = post.goal.numpy(), float(post.log_evidence[-1])
            else:
                program = timed_goal_model if model == "free" else fixed_timing(timed.grid, timed_goal_model)
                post = enumerate_posterior(program, scene, y, timed, max_plate_nesting=0)
                probs, log_evidence = post.step_probs(scene.goal_name).numpy(), float(post.log_evidence)
            posteriors[(g, r)] = probs
            row, col = target_row_col(g)
            rows.append(dict(target=g, report_number=report_number(g), row=row, col=col,
                             side="left" if col < 2 else "right", rep=r, seed=trial_seed,
                             settling_frame=settling_frame(probs, g), final_p_true=float(probs[-1, g]),
                             final_correct=bool(probs[-1].argmax() == g), frames=len(y),
                             arrival_frame=arrival,
                             duration_s=duration_s, onset_s=onset_s, log_evidence=log_evidence))
    return pd.DataFrame(rows), posteriors


def anova_row_side(trials: pd.DataFrame, unit: str = "target") -> pd.DataFrame:
    """Two-way ANOVA (type II, main effects) of the settling frame on row and side (statsmodels).

    ``unit="target"`` (default): on the mean settling frame of each target (one row per target,
    so 16 targets leave 16 - 1 - 3 - 1 = 11 residual degrees of freedom). With the same number
    of reaches per target this is the exact F test of the mixed model with a random intercept
    per target (the reaches are subsamples of their target). ``unit="trial"``: every reach as an
    independent unit (residual df = reaches - 5), the report's pseudo-replicated analysis.

    :param trials: :func:`run_experiment`'s table (``target``, ``row``, ``side``, ``settling_frame``).
    :returns: statsmodels' ``anova_lm`` table: rows ``C(row)``, ``C(side)``, ``Residual``; columns
        ``sum_sq``, ``df``, ``F``, ``PR(>F)``.
    """
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    if unit not in UNITS:
        raise ValueError(f"anova_row_side: unit must be one of {UNITS}, got {unit!r}")
    if unit == "target":
        trials = trials.groupby(["target", "row", "side"], as_index=False).settling_frame.mean()
    fit = ols("settling_frame ~ C(row) + C(side)", data=trials).fit()
    return sm.stats.anova_lm(fit, typ=2)


def mixed_row_side(trials: pd.DataFrame) -> pd.DataFrame:
    """The settling frame on row and side as a linear mixed model with the target as grouping
    factor (statsmodels ``mixedlm(..., groups=target)``, REML): a random intercept per target,
    the reaches within it as repeated measurements.

    :returns: one row per term, ``C(row)`` and ``C(side)``: the Wald ``chi2``, its ``df`` (3 and
        1) and ``p`` (asymptotic), and ``target_var`` / ``residual_var`` the variance components.
    """
    import warnings

    import pandas as pd
    from statsmodels.formula.api import mixedlm

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # the boundary (target variance 0) and convergence notes
        fit = mixedlm("settling_frame ~ C(row) + C(side)", trials, groups=trials["target"]).fit(reml=True)
    terms = fit.wald_test_terms(scalar=True).summary_frame()
    rows = [{"term": t, "chi2": float(terms.loc[t, "chi2"]), "df": int(terms.loc[t, "df constraint"]),
             "p": float(terms.loc[t, "P>chi2"])} for t in ("C(row)", "C(side)")]
    out = pd.DataFrame(rows).set_index("term")
    out["target_var"] = float(fit.cov_re.iloc[0, 0])
    out["residual_var"] = float(fit.scale)
    return out
