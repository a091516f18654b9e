"""The modules that moved when models/btom/ became subpackages (issue 29), importable at their old
paths for one release with a ``DeprecationWarning`` naming the new one.

``import ppl_ige.models.btom.trucks_model`` (or ``from ppl_ige.models.btom.trucks_model import
FoodTruckScene``) finds no file any more; :func:`ppl_ige.deprecation.moved_modules` answers for the old names
only, warns, and hands back the new module itself (the same object, so ``monkeypatch`` and
``isinstance`` see one module). Names of the old ``people`` module are answered by
:mod:`ppl_ige.models.btom.people` (:func:`ppl_ige.deprecation.renamed_exports`); ``data`` kept its path
(now a package that exports the same names). docs/changelog.md lists the table.
"""

from __future__ import annotations

from ppl_ige.deprecation import moved_modules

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


def install() -> None:
    """Keep the old paths importable, each warning once with its new path
    (:func:`ppl_ige.deprecation.moved_modules`)."""
    moved_modules(PACKAGE, MOVED)
