"""The validation layer: every input file is checked whole, and every amount of work bounded,
before any work starts (docs/architecture.md, "Validation").

- :mod:`.json_files`: strict JSON read and checked against the format's JSON Schema;
- :mod:`.csv_files`: CSV tables of numbers, and rows of text, with size limits;
- :mod:`.text_files`: what both read first (the file's UTF-8 text, or a one-line reason): only a
  regular file, its bytes capped while reading;
- :mod:`.schema_parts`: builders of the schemas' fragments, whose descriptions the messages quote;
- :mod:`.limits`: bounds on particles, samples and the like from the memory they need, and on
  simulation steps (``PPL_IGE_STEP_BUDGET``);
- :mod:`.output_files`: every file a command writes: refused before any work when it is a
  symlink, a special file or an existing file (without ``--overwrite``), written to a temporary
  file and renamed, nothing left behind on failure;
- :mod:`.errors`: :class:`InputFileError` and :class:`LimitError` (both ``ValueError``), which
  the ``ppl-ige`` command reports as one line and exit status 2.
"""

from ..lazy import lazy_exports
from .errors import InputFileError, LimitError

_WHERE = {
    "read_json_file": "json_files",
    "check_document": "json_files",
    "field_name": "json_files",
    "parse_strict_json": "json_files",
    "read_csv_rows": "csv_files",
    "read_number_table": "csv_files",
    "number_cell": "csv_files",
    "MAX_CELL_CHARS": "csv_files",
    "quoted_cell": "csv_files",
    "quoted_header": "csv_files",
    "looks_like_names": "csv_files",
    "check_memory": "limits",
    "memory_limit_bytes": "limits",
    "check_simulation_steps": "limits",
    "step_budget": "limits",
    "read_capped_bytes": "text_files",
    "check_output_path": "output_files",
    "atomic_output": "output_files",
    "write_failure": "output_files",
}

__all__ = ["InputFileError", "LimitError", *_WHERE]


# the readers on first use, so importing the errors (as the ``ppl-ige`` parser does) does not import
# numpy and jsonschema
__getattr__, __dir__ = lazy_exports(__name__, {name: f".{module}" for name, module in _WHERE.items()})
