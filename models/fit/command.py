"""``ppl-ige fit MODEL``: fit a model's free parameters to people's recordings or judgments.

Each model family that can be fitted provides a ``register_fit_*(subparsers, add_command)``
function that adds its sub-command here: ``fit reach`` (a person's reaching, from labelled
demonstrations) and ``fit food-trucks`` (hierarchical fits of the BToM observer to people's
ratings).
"""

from __future__ import annotations

from ..common.cli_support import add_command


def register(subparsers) -> None:
    """Add ``fit`` with its sub-commands ``reach`` and ``food-trucks``."""
    from ..btom.fit_command import register_fit_food_trucks
    from ..reaching.fit_command import register_fit_reach

    fit = subparsers.add_parser(
        "fit",
        help="fit a model's parameters to people's data (reach, food-trucks)",
        description="Fit a model's free parameters to people's data, with their uncertainty.",
    )
    sub = fit.add_subparsers(dest="fit_command", parser_class=type(fit), metavar="MODEL", required=True)
    register_fit_reach(sub, add_command)
    register_fit_food_trucks(sub, add_command)
