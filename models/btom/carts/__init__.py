"""Experiment 2, the food carts ("what is where"): :mod:`~ppl_ige.models.btom.carts.world` (states,
moves, percepts, priors, paths), :mod:`~ppl_ige.models.btom.carts.model` (agent, observer program,
the lesions' replacements), :mod:`~ppl_ige.models.btom.carts.experiment` (the runner and the
correlation with the authors' predictions), :mod:`~ppl_ige.models.btom.carts.plots`. The stimuli,
built in code from the authors' MATLAB, are data: :mod:`ppl_ige.models.btom.data.cart_layout` and
:mod:`ppl_ige.models.btom.data.cart_stimuli`. :mod:`ppl_ige.models.btom.food_carts` gathers the experiment's
names."""
