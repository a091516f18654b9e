"""Experiment 1, the food trucks: :mod:`.world` (grid, moves, visibility, paths), :mod:`.model`
(task, planner, observer program, forward filter), :mod:`.experiment` (the runner and the
correlation with the authors' predictions), :mod:`.plots`. :mod:`ppl_ige.models.btom.food_trucks`
gathers their names in one namespace."""
