"""``ppl-ige batch`` and ``ppl-ige sweep``: many recordings or parameter settings at once, on an
embedded Dask cluster or an existing one (README, "Beyond one machine")."""

from __future__ import annotations

from ..common.cli_support import add_command


def register(subparsers) -> None:
    """Add ``batch`` (``reach``, ``park``) and ``sweep`` (``food-trucks``, ``grid-game``)."""
    from .recordings_command import register_batch
    from .sweep_command import register_sweeps

    batch = subparsers.add_parser("batch", help="score every recording of a folder (reach, park) on Dask",
                                  description="Score many recordings at once: one row per recording.")
    register_batch(batch.add_subparsers(dest="batch_command", parser_class=type(batch), metavar="BODY",
                                        required=True), add_command)
    sweep = subparsers.add_parser(
        "sweep", help="a model over a grid of betas or seeds (food-trucks, grid-game)",
        description="Run a model over a grid of parameters or seeds: one row per item.")
    register_sweeps(sweep.add_subparsers(dest="sweep_command", parser_class=type(sweep), metavar="MODEL",
                                         required=True), add_command)
