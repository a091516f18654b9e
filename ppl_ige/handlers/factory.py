"""The one way a handler function is made from its Messenger, as ``pyro.poutine`` makes its own.

Every handler of :mod:`ppl_ige.handlers` is ``handler(fn=None, **options)``: given a model
``fn`` it returns the model run under a new Messenger (``cache(model, store=memo)``); without
one it returns the Messenger, a context manager (``with replace(type="plan", implementation=f):``).
The options are the Messenger's own arguments. A handler whose call order changed also takes
its old order for one release, with a ``DeprecationWarning`` that names the new form
(:func:`ppl_ige.deprecation.warn`).
"""

from __future__ import annotations

import functools

__all__ = ["make_handler"]


def make_handler(messenger_cls, legacy=None):
    """A decorator that turns a documented stub into the handler of ``messenger_cls``.

    :param messenger_cls: the ``pyro.poutine.messenger.Messenger`` subclass.
    :param legacy: None, or ``legacy(fn, args, kwargs) -> (fn, kwargs) | None``: recognizes an old
        call order (and warns, :func:`ppl_ige.deprecation.warn`), returning the model and the
        Messenger's keyword arguments; None where the call is in the new form.
    :returns: the decorator; the handler keeps the stub's name, signature and docstring.
    """

    def decorate(stub):
        @functools.wraps(stub)
        def handler(fn=None, *args, **kwargs):
            old = None if legacy is None else legacy(fn, args, kwargs)
            if old is not None:
                (fn, kwargs), args = old, ()
            if fn is not None and not callable(fn):
                raise TypeError(f"{stub.__name__}: the model must be callable, got {fn!r}")
            messenger = messenger_cls(*args, **kwargs)
            return messenger if fn is None else functools.update_wrapper(messenger(fn), fn, updated=())

        return handler

    return decorate
