"""The BToM data: the authors' release (clbaker/BToM) converted to JSON and CSV files on the
user's machine, never files of this repository. This package imports nothing else of the family.

* :mod:`.files`: where the data live and loading both experiments (its names are this package's,
  ``from ppl_ige.models.btom.data import load_exp1`` as before the package);
* :mod:`.schemas` and :mod:`.checks`: each file's JSON schema and the numpy checks of its arrays
  and cross-references;
* :mod:`.judgments`: people's judgments in the long CSV format;
* :mod:`.release` and :mod:`.fetch`: converting the authors' release and downloading it
  (``ppl-ige data fetch``); :mod:`.cart_layout` and :mod:`.cart_stimuli`: Experiment 2's
  stimuli, which the release holds only as MATLAB code, built in code.
"""

from .files import (  # the data API, at ppl_ige.models.btom.data as before the package
    ANALYSED_EXCLUDED,
    ENV_VAR,
    EXP1_FILES,
    EXP2_FILES,
    MOTION_HEURISTIC_FILES,
    PEOPLE_FILES,
    RATING_SCALES,
    SCENARIO_COUNTS,
    DataNotFound,
    Exp1Data,
    Exp2Data,
    check_people,
    exp2_in_release_order,
    find_data_dir,
    load_exp1,
    load_exp2,
    load_motion_heuristic,
    load_people,
    parse_scale,
    read_json,
    user_data_dir,
)

__all__ = ["ANALYSED_EXCLUDED", "ENV_VAR", "EXP1_FILES", "EXP2_FILES", "MOTION_HEURISTIC_FILES",
           "PEOPLE_FILES", "RATING_SCALES", "SCENARIO_COUNTS", "DataNotFound", "Exp1Data", "Exp2Data",
           "check_people", "exp2_in_release_order", "find_data_dir", "load_exp1", "load_exp2",
           "load_motion_heuristic", "load_people", "parse_scale", "read_json", "user_data_dir"]
