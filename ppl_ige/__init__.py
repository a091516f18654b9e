"""ppl_ige: an intuitive game engine embedded in Pyro.

Physics (MuJoCo), planning (iLQG, value iteration, POMDP and game planners) and agent
primitives are Pyro effectful functions; models are ordinary Pyro programs, inverted by
:mod:`ppl_ige.inference`.

The primitives and submodules are imported on first use (:func:`ppl_ige.lazy.lazy_exports`,
PEP 562), so that importing a submodule such as the command line's does not pay for Pyro and
torch up front.
"""

from . import command_start  # noqa: F401, I001 - first: Ctrl-C while ``ppl-ige`` starts is one line

from .lazy import lazy_exports
from .primitive_table import AGENT_PRIMITIVES

_SUBMODULES = ("handlers", "goals", "protocols", "threads", "agents", "distributions", "physics", "planning",
               "inference", "perception", "validation", "parallel")

__all__ = [*AGENT_PRIMITIVES, "handlers", "goals", "protocols", "threads"]
__version__ = "0.1.0"

__getattr__, __dir__ = lazy_exports(__name__, {**dict.fromkeys(AGENT_PRIMITIVES, ".primitives"),
                                               **{name: f".{name}" for name in _SUBMODULES}})
