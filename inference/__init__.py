"""Inference handlers that invert ppl_ige models: enumeration, importance sampling, SMC.

All return a :class:`Posterior`. ``enumerate``, the old name of :func:`enumerate_posterior`,
imports for one release with a ``DeprecationWarning``.
"""

from ppl_ige.deprecation import renamed_exports

from .enumeration import enumerate_posterior
from .importance import importance
from .posterior import Posterior
from .smc import smc

__all__ = ["enumerate_posterior", "importance", "smc", "Posterior"]

__getattr__ = renamed_exports(__name__, {"enumerate": "enumerate_posterior"}, globals(),
                              "the old name shadowed the built-in")
