"""Every tutorial's stored outputs are current: the notebook was run top to bottom and kept.

The documentation renders the notebooks' stored outputs (``nb_execution_mode = "off"`` in
docs/conf.py); test_tutorials.py runs them on small settings. This checks what is stored,
without running anything: every non-empty code cell was executed, in order, in one kernel
session (execution counts 1, 2, 3, ...), by tutorials/execute.py from the source it has now
(its stamp is the SHA-256 of the cell's current source), and no stored output is an error.
"""

import importlib.util
from pathlib import Path

import nbformat
import pytest

FOLDER = Path(__file__).resolve().parents[2] / "tutorials"
TUTORIALS = sorted(FOLDER.glob("*.ipynb"))
_spec = importlib.util.spec_from_file_location("execute_tutorials", FOLDER / "execute.py")
execute_tutorials = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(execute_tutorials)


def _code_cells(path):
    nb = nbformat.read(path, as_version=4)
    return [(i, c) for i, c in enumerate(nb.cells) if c.cell_type == "code" and c.source.strip()]


def test_there_are_tutorials():
    assert TUTORIALS, "no notebooks under tutorials/"


@pytest.mark.parametrize("path", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_stored_outputs_are_current(path):
    cells = _code_cells(path)
    assert cells, f"{path.name}: no code cells"
    not_run = [i for i, c in cells if c.get("execution_count") is None]
    assert not not_run, f"{path.name}: code cells {not_run} have no stored outputs (never run)"
    counts = [c.execution_count for _, c in cells]
    assert counts == list(range(1, len(cells) + 1)), (
        f"{path.name}: execution counts {counts} are not one run top to bottom"
    )
    errors = [
        (i, o.get("ename")) for i, c in cells for o in c.get("outputs", []) if o.get("output_type") == "error"
    ]
    assert not errors, f"{path.name}: stored error outputs in cells {errors}"
    stale = [
        i
        for i, c in cells
        if c.metadata.get(execute_tutorials.STAMP, {}).get("source_sha256")
        != execute_tutorials.source_digest(c.source)
    ]
    assert not stale, (
        f"{path.name}: code cells {stale} changed since their outputs were stored: "
        f"python tutorials/execute.py tutorials/{path.name}"
    )
