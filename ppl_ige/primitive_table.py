"""Every effectful primitive of the engine, in one table (no imports: the package's lazy
exports read it without loading Pyro).

Each row is a message type that ``pyro.poutine.runtime.effectful`` sends through Pyro's
handler stack, the module that defines the effectful function, and what it computes. Every
handler of :mod:`ppl_ige.handlers` checks the types it is given against this table, and
``record()`` keeps all of them by default.
"""

PRIMITIVES = {
    "plan": (".primitives", "a plan of a task for a body (by its planner)"),
    "simulate": (".primitives", "states of a body rolled forward under a plan"),
    "act": (".primitives", "the distribution of an agent's observable action"),
    "perceive": (".primitives", "the distribution of an agent's percept"),
    "update_belief": (".primitives", "the distribution of an agent's next belief"),
    "ekf_precomputation": (".distributions.precompute",
                           "the trajectory EKF's observation-independent covariances and gains"),
}
"""type -> (the module, relative to ``ppl_ige``, that defines it; what it computes)."""

PRIMITIVE_TYPES = tuple(PRIMITIVES)
"""The message types of every effectful primitive."""

AGENT_PRIMITIVES = tuple(t for t, (module, _) in PRIMITIVES.items() if module == ".primitives")
"""The primitives of :mod:`ppl_ige.primitives` (``ige.plan``, ``ige.simulate``, ...)."""


def check_types(handler: str, types) -> tuple:
    """``types`` as a tuple, each one a row of the table; else a one-line ``ValueError``.

    :param handler: the handler's name, for the message.
    :param types: a type or an iterable of types.
    """
    types = (types,) if isinstance(types, str) else tuple(types)
    unknown = [t for t in types if t not in PRIMITIVES]
    if unknown:
        raise ValueError(f"{handler}: unknown primitive type {unknown[0]!r}; expected one of "
                         f"{PRIMITIVE_TYPES}")
    return types
