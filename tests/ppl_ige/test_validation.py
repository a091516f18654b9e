"""The validation layer on its own: strict JSON, schema messages, CSV limits, memory bounds.

Each case is a small file whose problem is known, checked against the one line the layer must
give (the file, the field, what was expected) or the value it must read.
"""

import json

import numpy as np
import pytest

from ppl_ige.validation import (
    InputFileError,
    LimitError,
    check_document,
    check_memory,
    memory_limit_bytes,
    read_csv_rows,
    read_json_file,
    read_number_table,
)
from ppl_ige.validation.schema_parts import array, integer, nullable, number, obj, vector

SCHEMA = obj({"frames": integer(2, 10, "frames"), "xyz": vector(3, number(minimum=-1, maximum=1)),
              "mt": nullable(obj({"a": number(minimum=0, what="a")}, required=("a",), what="{a}")),
              "rows": array(vector(2, number()), 1, 3, "1..3 pairs")},
             required=("frames",), what="a test document")


def write(tmp_path, text, name="f.json"):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


@pytest.mark.parametrize("text, message", [
    ('{"frames": NaN}', "f.json: NaN is not a JSON number"),
    ('{"frames": -Infinity}', "-Infinity is not a JSON number"),
    ('{"frames": 1e400}', "the number 1e400 is too large for a double"),
    ('{"frames": 3, "frames": 4}', "the key 'frames' appears twice in one object"),
    ('[' * 100_000 + ']' * 100_000, "is nested too deeply to read"),
    ('{"frames": 3', "f.json is not valid JSON: Expecting ',' delimiter (line 1, column 13)"),
    ('', "f.json is empty"),
    (b'{"frames": "\xff"}', "f.json is not UTF-8 text (byte 12)"),
])
def test_strict_reading(tmp_path, text, message):
    with pytest.raises(InputFileError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_json_file(write(tmp_path, text), SCHEMA, "test file")


@pytest.mark.parametrize("doc, message", [
    ({}, "missing key 'frames'"),
    ({"frames": 3, "colour": 1}, "unknown key 'colour'; the known keys are ['frames', 'mt', 'rows', 'xyz']"),
    ({"frames": "3"}, "frames: expected frames 2..10, got '3'"),
    ({"frames": 30}, "frames: expected frames 2..10, got 30"),
    ({"frames": 3, "xyz": [0, 0]}, "xyz: expected a list of 3 numbers, got a list of 2"),
    ({"frames": 3, "xyz": [0, 0, 2]}, "xyz[2]: expected a number >= -1 and <= 1, got 2"),
    ({"frames": 3, "mt": {"a": -1}}, "mt.a: expected a >= 0, got -1"),
    ({"frames": 3, "mt": {}}, "missing key 'a' in mt"),
    ({"frames": 3, "mt": 5}, "mt: expected null or {a}, got 5"),
    ({"frames": 3, "rows": [[1, 2]] * 4}, "rows: expected 1..3 pairs, got a list of 4"),
    ({"frames": 3, "xyz": [0, float("nan"), 0]}, "xyz[1]: expected a finite number, got nan"),
])
def test_schema_messages_name_the_field_and_what_was_expected(doc, message):
    with pytest.raises(InputFileError) as e:
        check_document(doc, SCHEMA, "doc")
    assert str(e.value).startswith("doc: ") and message in str(e.value), str(e.value)


def test_a_valid_document_is_read_as_it_is(tmp_path):
    doc = {"frames": 3, "xyz": [0.5, -1, 1], "mt": None, "rows": [[1, 2]]}
    assert read_json_file(write(tmp_path, json.dumps(doc)), SCHEMA, "test file") == doc
    with pytest.raises(InputFileError, match="f.json: 64 B, more than the 50 B a JSON input may have"):
        read_json_file(write(tmp_path, json.dumps(doc)), SCHEMA, "test file", max_bytes=50)
    with pytest.raises(InputFileError, match="test file .*missing.json does not exist"):
        read_json_file(tmp_path / "missing.json", SCHEMA, "test file")
    with pytest.raises(InputFileError, match="is a folder, not a file"):
        read_json_file(tmp_path, SCHEMA, "test file")


def test_number_tables(tmp_path):
    path = write(tmp_path, "x,y\n1,2\n,nan\n\n3.5,-4\n", "t.csv")
    got = read_number_table(path, ("x", "y"), "--t", 5, "5 rows")
    np.testing.assert_array_equal(got, [[1, 2], [np.nan, np.nan], [3.5, -4]])       # the blank line skipped
    for text, message in [
        ("x,y\n1,2\n3,4\n", "t.csv: more rows than 1 row"),
        ("x,z\n1,2\n", "the header must be x,y, got x,z"),
        ("x,y\n1,inf\n", "line 2, column y: 'inf' is not finite"),
        ("x,y\n1,abc\n", "line 2, column y: 'abc' is not a number"),
        ("x,y\n1\n", "line 2 has 1 cells, expected 2"),
        ("x,y\n1," + "9" * 20_000 + "\n", "line 2 has a cell of more than 10,000 characters"),
        ("x,y\n1,2\x00\n", "is not text (it holds NUL bytes)"),
        ("x,y\n", "no rows under the header"),
    ]:
        with pytest.raises(InputFileError, match=message.replace("(", r"\(").replace(")", r"\)")):
            read_number_table(write(tmp_path, text, "t.csv"), ("x", "y"), "--t", 1, "1 row")
    big = write(tmp_path, 'a\n"' + "x" * 200_000 + '"\n', "big.csv")
    with pytest.raises(InputFileError, match="big.csv: line 2"):
        read_csv_rows(big, "--t")


def test_memory_bounds(monkeypatch):
    monkeypatch.setenv("PPL_IGE_MEMORY_LIMIT", "1GiB")
    assert memory_limit_bytes() == 2**30
    assert check_memory("--n", 1000, 2**20, "an item") == 1024                      # the most that fit
    with pytest.raises(LimitError, match=r"--n 2,000: about 1.95 GiB of memory \(1 MiB for an item\), "
                                         r"more than the 1 GiB limit .* at most 1,024"):
        check_memory("--n", 2000, 2**20, "an item")
    monkeypatch.setenv("PPL_IGE_MEMORY_LIMIT", "lots")
    with pytest.raises(LimitError, match="must be a size like 4GiB"):
        memory_limit_bytes()
