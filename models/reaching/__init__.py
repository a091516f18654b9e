"""Goal inference from reaching: the report's first thrust (Figs. 1-5).

A humanoid's 6-DoF left arm reaches for one of 16 targets on a table; an observer sees the
hand frame by frame (a Kinect's skeleton track) and infers the target. The scene
(:class:`ReachingScene`) is a :class:`~ppl_ige.protocols.GoalScene` of the one goal-inference
program, :func:`ppl_ige.goals.goal_model`, inverted by ``ppl_ige.inference.enumerate`` (or
its fast path :func:`ppl_ige.goals.online_posterior`): the posterior over the 16 targets
after every frame. :mod:`.experiment` runs the report's experiment, :mod:`.continuous`
the programs with a target anywhere on the table and with an unknown sensor noise.
"""

from ppl_ige.lazy import lazy_exports

__all__ = [
    "ReachingScene", "target_index", "target_row_col", "report_number", "N_ROWS", "N_COLS", "N_TARGETS",
    "run_experiment", "anova_row_side", "REPORT_ANOVA",
    "table_rectangle", "reaching_continuous_model", "ScaledSensor", "reaching_noise_model",
    "synthetic_reach_to", "NOISE_SCALE_PRIOR",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    **dict.fromkeys(["ReachingScene", "target_index", "target_row_col", "report_number", "N_ROWS", "N_COLS",
                     "N_TARGETS"], ".scene"),
    **dict.fromkeys(["run_experiment", "anova_row_side", "REPORT_ANOVA"], ".experiment"),
    **dict.fromkeys(["table_rectangle", "reaching_continuous_model", "ScaledSensor", "reaching_noise_model",
                     "synthetic_reach_to", "NOISE_SCALE_PRIOR"], ".continuous"),
})
