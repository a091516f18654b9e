"""Beliefs and desires: Baker, Jara-Ettinger, Saxe & Tenenbaum (2017)'s BToM, Experiments 1 (food
trucks) and 2 (food carts).

One toolkit for both: :mod:`.data` (finding and reading the authors' data), :mod:`.lesions`
(TrueBelief and NoCost as handlers over the same observer program), :mod:`.results` (what a
run returns). Per experiment: ``trucks_world`` / ``carts_world`` (the world),
``trucks_model`` / ``carts_model`` (the agent and the observer program),
``trucks_experiment`` / ``carts_experiment`` (the runner), ``trucks_plots`` /
``carts_plots``; :mod:`.food_trucks` and :mod:`.food_carts` gather each experiment's names.
The names below are imported on first use.
"""

from ppl_ige.lazy import lazy_exports

__getattr__, __dir__ = lazy_exports(__name__, {
    "find_data_dir": ".data", "DataNotFound": ".data", "load_exp1": ".data", "load_exp2": ".data",
    "Exp1Data": ".data", "Exp2Data": ".data",
    "MODELS": ".lesions", "lesion": ".lesions",
    "ExperimentResult": ".results",
    "run_experiment1": ".trucks_experiment", "run_experiment2": ".carts_experiment",
    "FoodTruckScene": ".trucks_model", "CartScene": ".carts_world",
    "scenario_from_path": ".trucks_world", "parse_path": ".trucks_world",
    "stimulus_scenario": ".trucks_world",
    "make_scenario": ".carts_world",
})
