"""The hierarchical model of people's ratings and its fits, under one name: the model
(:mod:`.generative`) and its fits by Pyro's SVI and NUTS (:mod:`.inference_fits`).

This module only gathers the two; each concept is written in the module below it, which
imports neither this one nor the other's fits (the model does not know how it is fitted).
"""

from .generative import *  # noqa: F403 - the model's public names, as generative.__all__ lists them
from .generative import __all__ as _model_names
from .inference_fits import Fit, fit_nuts, fit_svi

__all__ = list(_model_names) + ["Fit", "fit_svi", "fit_nuts"]
