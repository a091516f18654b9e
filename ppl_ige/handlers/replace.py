"""``replace``: swap a primitive's implementation (lesions, alternative planners)."""

from __future__ import annotations

from pyro.poutine.messenger import Messenger

from ..deprecation import renamed, warn
from ..primitive_table import check_types
from .factory import make_handler


class ReplaceMessenger(Messenger):
    """Run ``implementation`` in place of the implementation of every ``type`` message.

    ``implementation`` takes the primitive's own arguments. A lesioned model is the same program
    under this handler, not a copy of it (Baker et al. 2017's TrueBelief)::

        def true_belief(agent, belief, cell, world):
            return dist.Delta(agent.belief_of_world(world))   # knows the world
        with ige.handlers.replace(type="update_belief", implementation=true_belief):
            posterior = enumerate_posterior(observer, scene, path)

    Since the cache keys on the implementation that runs, a ``cache`` inside or outside this
    handler never mixes the lesioned results with the full model's (an implementation that
    ``cache`` has wrapped is re-wrapped, so it stays memoized).

    :param type: a primitive type (a row of :mod:`ppl_ige.primitive_table`).
    :param implementation: the function that runs instead.
    """

    def __init__(self, type: str, implementation):
        super().__init__()
        if not isinstance(type, str):
            raise TypeError(f"replace: type must be a primitive's name, got {type!r}")
        (self.type,) = check_types("replace", type)
        if not callable(implementation):
            raise TypeError(f"replace: the replacement for {type!r} must be callable, got {implementation!r}")
        self.implementation = implementation

    fn = renamed("implementation")
    """Deprecated name of :attr:`implementation` (it warns)."""

    def _process_message(self, msg):
        if msg["type"] == self.type and not msg["done"]:
            inner = msg["fn"]
            msg["fn"] = inner.rewrap(self.implementation) if hasattr(inner, "rewrap") else self.implementation


def _old_order(fn, args, kwargs):
    """``replace(type, fn, model=None)`` (before 0.2): ``(model, options)`` with a warning, else None."""
    if isinstance(fn, str):
        rest = list(args)
        type_ = fn
        implementation = rest.pop(0) if rest else kwargs.pop("implementation", None)
        model = rest.pop(0) if rest else kwargs.pop("model", None)
    elif "model" in kwargs or (fn is not None and "implementation" not in kwargs and "type" in kwargs):
        type_, implementation, model = kwargs.pop("type", None), fn, kwargs.pop("model", None)
    else:
        return None
    # stacklevel 3: this function, the handler, the user's line
    warn("replace(type, fn, model)", "replace(model, type=..., implementation=...)", stacklevel=3,
         why="the model first, as Pyro's handlers take it; without a model: "
             "replace(type=..., implementation=...)")
    return model, dict(type=type_, implementation=implementation, **kwargs)


@make_handler(ReplaceMessenger, legacy=_old_order)
def replace(fn=None, type=None, implementation=None):
    """Swap primitive ``type``'s implementation for ``implementation`` (:class:`ReplaceMessenger`):
    ``replace(model, type=..., implementation=...)`` or ``with replace(type=..., implementation=...):``.

    The old order ``replace(type, fn, model=None)`` works for one release and warns.

    :param fn: the model, or None: the Messenger, a context manager.
    :param type: the primitive type.
    :param implementation: the function that runs instead, with the primitive's arguments.
    """
