"""Running many items of a model's work, in one process or on a Dask cluster.

The general pieces: :func:`connect` (a Dask client: an existing scheduler or an embedded
``LocalCluster``), :func:`map_items` (the work over items, results in input order, each
item seeded by :func:`item_seed` from the run's seed and its key), :class:`Shared` (what
every item of a scene needs, computed once per run) and :class:`ResultTable` (a CSV
written as results arrive, resumable). ``ppl-ige batch`` and ``ppl-ige sweep`` are built
from them; docs/architecture.md, "Beyond one machine".
"""

from .cluster import SCHEDULER_ENV, available_cores, connect, describe
from .mapping import ItemResult, Shared, map_items
from .results_file import ResultTable
from .seeds import item_seed

__all__ = ["connect", "describe", "available_cores", "SCHEDULER_ENV", "map_items", "Shared", "ItemResult",
           "item_seed", "ResultTable"]
