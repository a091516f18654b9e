"""Goal inference when a movement's onset and duration are unknown (docs/architecture.md, "Timing").

Every goal is planned at a grid of durations (:mod:`.plans`); a hypothesis (goal, duration,
onset) is the hold at the start until its onset, the plan, and the hold at its end for as
long as the recording lasts (:mod:`.hold`); one batched filter scores every hypothesis
(:mod:`.tables`, :mod:`.likelihood`); :func:`timed_goal_model` is the Pyro program and
:func:`fixed_timing` its fixed-timing lesion; :func:`continuous_timed_goal_model` takes
any duration and onset (for importance sampling and SMC, :mod:`.continuous`).
"""

from .continuous import (
    DURATION_S,
    ONSET_S,
    PhaseTables,
    continuous_scores,
    continuous_timed_goal_model,
    continuous_timing_summary,
)
from .data import timed_observations
from .grid import FittsPrior, TimingGrid
from .hold import Hold, hold_linearizations
from .likelihood import TimedScores, timed_scores
from .online import OnlineTimedPosterior
from .plans import TimedPlans, plan_timed, retimed_controls
from .program import (
    DURATION,
    ONSET,
    FixedTimingMessenger,
    TimedPosterior,
    fixed_timing,
    timed_goal_model,
    timed_posterior,
    timing_summary,
)
from .tables import TimedTables, stationary_covariance

__all__ = [
    "FittsPrior",
    "TimingGrid",
    "Hold",
    "hold_linearizations",
    "TimedScores",
    "timed_scores",
    "TimedPlans",
    "plan_timed",
    "retimed_controls",
    "timed_goal_model",
    "fixed_timing",
    "FixedTimingMessenger",
    "timed_posterior",
    "TimedPosterior",
    "timing_summary",
    "DURATION",
    "ONSET",
    "TimedTables",
    "OnlineTimedPosterior",
    "stationary_covariance",
    "timed_observations",
    "PhaseTables",
    "continuous_scores",
    "continuous_timed_goal_model",
    "continuous_timing_summary",
    "DURATION_S",
    "ONSET_S",
]
