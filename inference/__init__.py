"""Inference handlers that invert ppl_ige models: enumeration, importance sampling, SMC.

All return a :class:`Posterior`. ``enumerate``, the old name of :func:`enumerate_posterior`,
imports for one release with a ``DeprecationWarning``.
"""

from .enumeration import deprecated_enumerate, enumerate_posterior
from .importance import importance
from .posterior import Posterior
from .smc import smc

__all__ = ["enumerate_posterior", "importance", "smc", "Posterior"]


def __getattr__(name):
    if name == "enumerate":
        return deprecated_enumerate()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
