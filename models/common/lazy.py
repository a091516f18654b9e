"""The families' lazy package exports: the engine's one mechanism, :func:`ppl_ige.lazy.lazy_exports`
(this module re-exports it for the code that imports it from here)."""

from ppl_ige.lazy import lazy_exports

__all__ = ["lazy_exports"]
