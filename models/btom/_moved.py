"""The modules that moved when models/btom/ became subpackages (issue 29), importable at their old
paths for one release with a ``DeprecationWarning`` naming the new one.

``import ppl_ige.models.btom.trucks_model`` (or ``from ppl_ige.models.btom.trucks_model import
FoodTruckScene``) finds no file any more; the finder below, last on ``sys.meta_path``, answers
for the old names only, warns, and hands back the new module itself (the same object, so
``monkeypatch`` and ``isinstance`` see one module). Names of the old ``people`` module are
answered by :mod:`ppl_ige.models.btom.people` (module ``__getattr__``); ``data`` kept its path
(now a package that exports the same names). docs/changelog.md lists the table.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

PACKAGE = "ppl_ige.models.btom"
MOVED = {
    "trucks_world": "trucks.world", "trucks_model": "trucks.model", "trucks_experiment": "trucks.experiment",
    "trucks_plots": "trucks.plots",
    "carts_world": "carts.world", "carts_model": "carts.model", "carts_experiment": "carts.experiment",
    "carts_plots": "carts.plots", "carts_stimuli": "data.cart_stimuli",
    "against_people": "people.against", "people_comparison": "people.comparison", "people_cv": "people.cv",
    "people_plots": "people.plots", "people_simulation": "people.synthetic",
    "data_schemas": "data.checks", "fetch": "data.fetch", "release": "data.release",
}
"""Old module (under ``ppl_ige.models.btom``) -> its new place (under the same package)."""


def warn_moved(old: str, new: str, caller_file: str | None = None) -> None:
    """A ``DeprecationWarning`` that ``old`` is now ``new``, pointed at the code that imported it
    (the first frame outside the import machinery, this module and ``caller_file``)."""
    frame, level = sys._getframe(1), 2
    skipped = (__file__, caller_file)
    while frame is not None:
        name = frame.f_code.co_filename
        internal = "importlib" in name and "_bootstrap" in name    # warnings.warn skips these itself
        if not internal and name not in skipped:
            break
        frame, level = frame.f_back, level + (not internal)
    warnings.warn(f"{old} has moved to {new}; the old name goes in the next release", DeprecationWarning,
                  stacklevel=level)


class _Alias(importlib.abc.Loader):
    """Loads an old name as the module at its new path."""

    def __init__(self, new: str):
        self.new = new
        self.spec = None

    def create_module(self, spec):
        warn_moved(spec.name, self.new)
        module = importlib.import_module(self.new)
        self.spec = module.__spec__
        return module

    def exec_module(self, module) -> None:
        module.__spec__ = self.spec      # the import system wrote the old name's spec over it


class _MovedFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        head, _, tail = fullname.rpartition(".")
        if head != PACKAGE or tail not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, _Alias(f"{PACKAGE}.{MOVED[tail]}"))


def install() -> None:
    """Put the finder on ``sys.meta_path`` once."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedFinder())
