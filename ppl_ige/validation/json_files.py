"""Reading a JSON input file whole and checking it against its format's schema before any work.

Every file format the library reads as JSON (scenes, recorded matches, the BToM data files, the
plan atlas's index, a batch run's record) has a JSON Schema (Draft 2020-12, checked by the
``jsonschema`` package) beside the code that reads it. :func:`read_json_file` reads the file
strictly and checks it whole; the first problem becomes one :class:`InputFileError` line that
names the file, the field (``targets[3][1]``) and what was expected:

    scene file lab.json: frames: expected a whole number of frames 2..1000, got '120'

Strict means: ``NaN``, ``Infinity`` and numbers that overflow a double are refused (Python's
``json`` reads them silently), a key given twice is refused (the second would silently win), a
file larger than ``max_bytes`` is refused before it is read, and nesting too deep to read is a
message, not a ``RecursionError``.

A schema's ``"description"`` of a value is what the message says was expected; without one the
message names the JSON type or bound that failed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from jsonschema import Draft202012Validator
from jsonschema.exceptions import relevance

from .errors import InputFileError
from .text_files import read_text

__all__ = ["read_json_file", "check_document", "parse_strict_json", "MAX_JSON_BYTES"]

MAX_JSON_BYTES = 64 * 2**20
"""The largest JSON input read (64 MiB): the biggest file any format needs, the Experiment 2
stimuli, is under 1 MiB."""

_VALIDATORS: dict[int, Draft202012Validator] = {}


def _validator(schema: dict) -> Draft202012Validator:
    """The checked validator of ``schema``, made once per schema object (the formats' schemas are
    module constants, or built once: a schema built per call would add a validator per call)."""
    v = _VALIDATORS.get(id(schema))
    if v is None or v.schema is not schema:
        Draft202012Validator.check_schema(schema)
        v = _VALIDATORS[id(schema)] = Draft202012Validator(schema)
    return v


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def field_name(path) -> str:
    """``targets[3][1]`` for the JSON path ``("targets", 3, 1)``; empty for ``()``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _type_name(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "text"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return "an object"


def _branch_error(error):
    """For an ``anyOf`` error, the error of the one branch the value is of the type of (a
    non-null value of a nullable field, a list where a list or a name is allowed), so the message
    names the nested field that failed; None where no single branch is that."""
    if error.validator != "anyOf" or not error.context:
        return None
    branches: dict = {}
    for e in error.context:
        branches.setdefault(e.schema_path[0], []).append(e)
    typed = [errs for errs in branches.values()
             if not any(e.validator == "type" and not e.relative_path for e in errs)]
    if len(typed) != 1:
        return None
    return max(typed[0], key=relevance)


def _message(error) -> str:
    """One line for the ``jsonschema`` error ``error``: the field, what was expected, what was found."""
    inner = _branch_error(error)
    if inner is not None:
        return _message(inner)
    where = field_name(error.absolute_path) or "(the file)"
    schema, value, keyword = error.schema, error.instance, error.validator
    expected = schema.get("description") if isinstance(schema, dict) else None
    inside = f" in {where}" if error.absolute_path else ""
    if keyword == "required":
        missing = [k for k in error.validator_value if isinstance(value, dict) and k not in value]
        return f"missing key {missing[0]!r}{inside}" if missing else f"{where}: {error.message}"
    if keyword == "additionalProperties":
        known = sorted(schema.get("properties", {}))
        extra = sorted(k for k in value if k not in known)
        return f"unknown key {extra[0]!r}{inside}; the known keys are {known}"
    if keyword in ("minItems", "maxItems") and expected is None:
        n = error.validator_value
        bound = "at least" if keyword == "minItems" else "at most"
        return f"{where}: expected {bound} {n} items, got {len(value)}"
    if keyword == "enum" and expected is None:
        return f"{where}: expected one of {error.validator_value}, got {_short(value)}"
    if expected is None:
        return f"{where}: {error.message}"
    got = _type_name(value) if isinstance(value, (list, dict)) else _short(value)
    return f"{where}: expected {expected}, got {got}"


def _non_finite(value, path):
    """The path and value of the first NaN or infinite number in ``value`` (a document built in
    Python rather than read strictly may hold them), or None."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (path, value)
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, (list, tuple)):
        items = enumerate(value)
    else:
        return None
    for k, v in items:
        found = _non_finite(v, (*path, k))
        if found is not None:
            return found
    return None


def check_document(document, schema: dict, where: str) -> None:
    """Check a parsed JSON ``document`` against ``schema``, and that no number in it is NaN or
    infinite (JSON Schema cannot say so).

    :param where: how the message names the document (``"scene file lab.json"``, ``"scene"``).
    :raises InputFileError: the first problem (``jsonschema``'s most relevant), and how many more.
    """
    bad = _non_finite(document, ())
    if bad is not None:
        path, value = bad
        field = field_name(path) or "(the file)"
        raise InputFileError(f"{where}: {field}: expected a finite number, got {value!r}")
    errors = list(_validator(schema).iter_errors(document))
    if errors:
        first = max(errors, key=relevance)  # the shallowest, not descending into anyOf's branches
        more = f" (and {len(errors) - 1} more problems)" if len(errors) > 1 else ""
        raise InputFileError(f"{where}: {_message(first)}{more}")


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a JSON number (write a finite number, or null where allowed)")


def _finite_float(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):
        raise ValueError(f"the number {text[:40]} is too large for a double")
    return value


def _unique_keys(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"the key {k!r} appears twice in one object")
        out[k] = v
    return out


def parse_strict_json(text: str):
    """``json.loads`` that refuses NaN, Infinity, overflowing numbers and repeated keys.

    :raises ValueError: with the reason (a ``json.JSONDecodeError`` for bad syntax).
    :raises RecursionError: nesting deeper than Python's recursion limit.
    """
    return json.loads(
        text, parse_constant=_refuse_constant, parse_float=_finite_float, object_pairs_hook=_unique_keys
    )


def read_json_file(path, schema: dict | None, what: str, max_bytes: int = MAX_JSON_BYTES):
    """Read and check the JSON file ``path`` (a path or a package resource) whole.

    :param schema: the format's JSON Schema (None: any JSON value).
    :param what: what the file is, for the message (``"scene file"``).
    :returns: the parsed document.
    :raises InputFileError: the file is missing, a folder, unreadable, too large, not UTF-8, not
        strict JSON, nested too deeply, or not of the format; the message names the file.
    """
    path = path if hasattr(path, "read_bytes") else Path(path)
    where = f"{what} {path}"
    text = read_text(path, where, max_bytes, "JSON")
    try:
        document = parse_strict_json(text)
    except json.JSONDecodeError as e:
        what_went = (
            "is empty"
            if not text.strip()
            else f"is not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})"
        )
        raise InputFileError(f"{where} {what_went}") from None
    except RecursionError:
        raise InputFileError(f"{where} is nested too deeply to read") from None
    except ValueError as e:
        raise InputFileError(f"{where}: {e}") from None
    if schema is not None:
        check_document(document, schema, where)
    return document
