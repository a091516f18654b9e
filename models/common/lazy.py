"""Lazy re-exports for a family package (PEP 562), so ``ppl-ige --help`` imports no model."""

from __future__ import annotations

import importlib


def lazy_exports(package: str, exports: dict[str, str]):
    """``(__getattr__, __dir__)`` for a package whose public names live in its submodules.

    :param package: the package's ``__name__``.
    :param exports: public name -> the submodule (relative, e.g. ``".model"``) that defines it.
    """

    def __getattr__(name):
        if name in exports:
            return getattr(importlib.import_module(exports[name], package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(exports)

    return __getattr__, __dir__
