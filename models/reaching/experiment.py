"""The report's reaching experiment: noisy reaches to every target, inferred frame by frame,
and the two-way ANOVA of the settling frame on the target's row and side."""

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

__all__ = ["run_experiment", "anova_row_side", "REPORT_ANOVA"]

REPORT_ANOVA = {"row": {"F": 12.53, "df": (3, 79), "p": "< 0.00001"},
                "side": {"F": 4.44, "df": (1, 79), "p": "< 0.05"}}
"""The report's two-way ANOVA of the settling frame on row and side (its denominators as printed)."""


def run_experiment(scene: ReachingScene, reaches_per_target: int = 5, seed: int = 0,
                   method: str = "enumerate", targets=None,
                   progress: bool = True) -> tuple[pd.DataFrame, dict]:
    """The report's experiment: noisy reaches to each target, inferred frame by frame.

    :returns: a DataFrame (one row per trial: target, row, col, side, seed, settling frame,
        final P(true), final MAP correct) and the per-trial posteriors {(target, rep): (n, 16)}.
    """
    import pandas as pd

    if method not in ("enumerate", "online"):
        raise ValueError(f"run_experiment: method must be 'enumerate' or 'online', got {method!r}")
    targets = range(N_TARGETS) if targets is None else targets
    rows, posteriors = [], {}
    with ige.handlers.cache():
        plans = plan_all_goals(scene)
        trials = [(g, r) for g in targets for r in range(reaches_per_target)]
        for g, r in tqdm(trials, desc="reaches", disable=not progress):
            trial_seed = seed * 100003 + g * 101 + r
            y = synthetic_observations(scene, g, trial_seed, plans=plans)
            if method == "enumerate":
                probs = enumerated_posterior(scene, y).numpy()
            else:
                probs = online_posterior(scene, y, plans).numpy()
            posteriors[(g, r)] = probs
            row, col = target_row_col(g)
            rows.append(dict(target=g, report_number=report_number(g), row=row, col=col,
                             side="left" if col < 2 else "right", rep=r, seed=trial_seed,
                             settling_frame=settling_frame(probs, g), final_p_true=float(probs[-1, g]),
                             final_correct=bool(probs[-1].argmax() == g)))
    return pd.DataFrame(rows), posteriors


def anova_row_side(trials: pd.DataFrame) -> pd.DataFrame:
    """Two-way ANOVA (type II, main effects) of the settling frame on row and side (statsmodels)."""
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    fit = ols("settling_frame ~ C(row) + C(side)", data=trials).fit()
    return sm.stats.anova_lm(fit, typ=2)

