"""Many items at once: ``ppl-ige batch reach|park`` (every recording scored) and ``ppl-ige sweep
food-trucks|grid-game`` (a model over a grid of parameters or seeds), on Dask
(:mod:`ppl_ige.parallel`)."""
