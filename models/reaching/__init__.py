"""Goal inference from reaching: the report's first thrust (Figs. 1-5)."""

from ppl_ige.models.common.lazy import lazy_exports

__all__ = [
    "ReachingScene", "reaching_model", "target_index", "target_row_col", "report_number",
    "plan_all_targets", "synthetic_reach", "infer_online", "infer_enumerate", "settling_frame",
    "run_experiment", "anova_row_side", "REPORT_ANOVA",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "N_ROWS": ".model",
    "N_COLS": ".model",
    "N_TARGETS": ".model",
    "REPORT_ANOVA": ".model",
    "target_index": ".model",
    "target_row_col": ".model",
    "report_number": ".model",
    "ReachingScene": ".model",
    "reaching_model": ".model",
    "plan_all_targets": ".model",
    "infer_enumerate": ".model",
    "infer_online": ".model",
    "synthetic_reach": ".model",
    "settling_frame": ".model",
    "run_experiment": ".model",
    "anova_row_side": ".model",
    "default_scene": ".model",
    "observations_from": ".model",
})
