"""ppl_ige: an intuitive game engine embedded in Pyro.

Physics (MuJoCo), planning (iLQG, value iteration, POMDP and game planners) and agent
primitives are Pyro effectful functions; models are ordinary Pyro programs, inverted by
:mod:`ppl_ige.inference`.

The primitives and handlers are imported on first use (PEP 562), so that importing a
submodule such as the command line's does not pay for Pyro and torch up front.
"""

from . import command_start  # noqa: F401, I001 - first: Ctrl-C while ``ppl-ige`` starts is one line

import importlib

__all__ = ["plan", "simulate", "act", "perceive", "update_belief", "handlers", "goals", "protocols",
           "threads"]
__version__ = "0.1.0"

_PRIMITIVES = {"plan", "simulate", "act", "perceive", "update_belief"}
_SUBMODULES = {"handlers", "goals", "protocols", "threads", "agents", "distributions", "physics", "planning",
               "inference",
               "perception"}


def __getattr__(name):
    if name in _PRIMITIVES:
        return getattr(importlib.import_module(".primitives", __name__), name)
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'ppl_ige' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
