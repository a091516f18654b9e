"""Experiment 2, the food carts ("what is where"): :mod:`.world` (states, moves, percepts, priors,
paths), :mod:`.model` (agent, observer program, the lesions' replacements), :mod:`.experiment`
(the runner and the correlation with the authors' predictions), :mod:`.plots`, and the stimuli
built in code from the authors' MATLAB (:mod:`.layout`, :mod:`.stimuli`).
:mod:`ppl_ige.models.btom.food_carts` gathers their names in one namespace."""
