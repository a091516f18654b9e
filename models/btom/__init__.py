"""Beliefs and desires: Baker, Jara-Ettinger, Saxe & Tenenbaum (2017)'s BToM, Experiments 1 (food
trucks) and 2 (food carts).

Subpackages, each importing only the ones before it:

* :mod:`.data`: finding, reading and checking the authors' data (:mod:`.data.files`,
  :mod:`.data.schemas`, :mod:`.data.checks`), people's judgments in the long CSV format
  (:mod:`.data.judgments`), converting and fetching the release (:mod:`.data.release`,
  :mod:`.data.fetch`; Experiment 2's stimuli built in code from the authors' MATLAB:
  :mod:`.data.cart_layout`, :mod:`.data.cart_stimuli`). It imports nothing else of the family.
* :mod:`.trucks` (Experiment 1) and :mod:`.carts` (Experiment 2): ``world``, ``model`` (the
  agent and the observer program), ``experiment`` (the runner), ``plots``.
* :mod:`.lesions` (TrueBelief and NoCost as handlers over the same observer program) and
  :mod:`.results` (what a run returns), shared by both experiments.
* :mod:`.people`: the models held against people's judgments (correlations, bootstrap,
  cross-validated beta, simulation, plots); :mod:`.fit`: the models fitted to people's ratings.

:mod:`.food_trucks` and :mod:`.food_carts` gather each experiment's names; :mod:`.command`,
:mod:`.data_command` and :mod:`.fit_command` are the ``ppl-ige`` commands. The modules' old
flat paths (``trucks_model``, ``people_comparison``, ...) still import for one release, with a
``DeprecationWarning`` (:mod:`._moved`). The names below are imported on first use.
"""

from ppl_ige.lazy import lazy_exports

from . import _moved

_moved.install()

__getattr__, __dir__ = lazy_exports(__name__, {
    "find_data_dir": ".data.files", "DataNotFound": ".data.files", "load_exp1": ".data.files",
    "load_exp2": ".data.files", "Exp1Data": ".data.files", "Exp2Data": ".data.files",
    "MODELS": ".lesions", "lesion": ".lesions",
    "ExperimentResult": ".results",
    "run_experiment1": ".trucks.experiment", "run_experiment2": ".carts.experiment",
    "FoodTruckScene": ".trucks.model", "CartScene": ".carts.world",
    "scenario_from_path": ".trucks.world", "parse_path": ".trucks.world",
    "stimulus_scenario": ".trucks.world",
    "make_scenario": ".carts.world",
})
