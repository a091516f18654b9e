"""Experiment 1, the food trucks: :mod:`~ppl_ige.models.btom.trucks.world` (grid, moves, visibility,
paths), :mod:`~ppl_ige.models.btom.trucks.model` (task, planner, observer program, forward filter),
:mod:`~ppl_ige.models.btom.trucks.experiment` (the runner and the correlation with the authors'
predictions), :mod:`~ppl_ige.models.btom.trucks.plots`. :mod:`ppl_ige.models.btom.food_trucks` gathers their
names in one namespace."""
