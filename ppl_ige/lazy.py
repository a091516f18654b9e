"""The one way a package of the engine or of the models loads its public names on first use (PEP 562).

A package's ``__init__`` maps each public name to the submodule that defines it and sets
``__getattr__, __dir__ = lazy_exports(__name__, exports)``: importing the package then imports
none of its submodules, so ``ppl-ige --help`` loads no model and importing
``ppl_ige.validation``'s errors loads neither numpy nor jsonschema.
"""

from __future__ import annotations

import importlib
import sys

from .deprecation import warn

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict[str, str], renamed: dict[str, str] | None = None):
    """``(__getattr__, __dir__)`` for a package whose public names live in its submodules.

    :param package: the package's ``__name__``.
    :param exports: public name -> the submodule (relative, e.g. ``".model"``) that defines it; a
        name mapped to its own submodule (``"handlers": ".handlers"``) is that submodule.
    :param renamed: old name -> its new public name in ``exports``: reading the old name warns
        (:func:`ppl_ige.deprecation.warn`, naming the new one) and returns the new object. Old names
        are not listed by ``__dir__``.
    """
    renamed = renamed or {}

    def __getattr__(name):
        if name in exports:
            target = exports[name]
            module = importlib.import_module(target, package)
            return module if target == f".{name}" else getattr(module, name)
        if name in renamed:
            warn(f"{package}.{name}", f"{package}.{renamed[name]}")
            return __getattr__(renamed[name])
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__
