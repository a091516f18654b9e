"""NUTS's default settings for the ratings model (a leaf module: the command line's parser reads
them without importing Pyro).

Chosen on Experiment 1 (issue 28) by a rule written before the runs: 4 chains x (300 warm-up +
500) with the offsets and scales centred, 2 worker processes, met R-hat max < 1.01, no
divergences and <= 15 minutes on a 2-core machine on every one of seeds 0, 1, 2, and was then run
on fresh seeds 3 and 4 (benchmarks/results_fit_food_trucks.md, "NUTS").
"""

from __future__ import annotations

__all__ = ["NUTS_CHAINS", "NUTS_CENTRED"]

NUTS_CHAINS = 4
"""Chains (sampled at once, one worker process each up to the CPUs: :mod:`.parallel_chains`)."""

NUTS_CENTRED = True
"""The offsets and log scales sampled centred (:func:`.generative.centred_sites`), the form NUTS
mixes best in with ~215 ratings per subject and quantity (SVI keeps :data:`.generative.CENTRED`)."""
