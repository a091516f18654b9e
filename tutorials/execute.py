"""Run tutorials top to bottom on their full settings and store their outputs, stamped with the
source they came from.

The documentation renders the stored outputs (docs/conf.py) and tests/tutorials/
test_stored_outputs.py checks that every code cell's stamp is the SHA-256 of its current source,
so a cell edited after the run (or added without running it) fails CI until the notebook is run
again with this script:

    python tutorials/execute.py                           # every notebook
    python tutorials/execute.py tutorials/06_manipulation.ipynb

The BToM tutorials read the authors' data from ``PPL_IGE_DATA`` (``ppl-ige data fetch``).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time
from pathlib import Path

STAMP = "ppl_ige"
"""The cell-metadata key of the stamp: ``{"source_sha256": ...}``."""


def source_digest(source: str) -> str:
    """The SHA-256 (hex) of a code cell's source, as stamped and as checked."""
    return hashlib.sha256(source.encode()).hexdigest()


def execute(path: Path, timeout: int = 1800) -> float:
    """Run one notebook in a fresh kernel (full settings: ``PPL_IGE_SMALL`` unset), stamp its code
    cells, write it back; returns the seconds it took. A cell that raises stops the run and the
    notebook is left as it was."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    t0 = time.perf_counter()
    NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    ).execute()
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.metadata[STAMP] = {"source_sha256": source_digest(cell.source)}
    nbformat.write(nb, path)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("notebooks", nargs="*", type=Path, help="default: every tutorials/*.ipynb")
    args = ap.parse_args()
    os.environ.pop("PPL_IGE_SMALL", None)
    os.environ.setdefault("MPLBACKEND", "Agg")
    notebooks = args.notebooks or sorted(Path(__file__).resolve().parent.glob("*.ipynb"))
    for path in notebooks:
        print(f"{path.name}: {execute(path):.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
