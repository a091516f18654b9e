"""Fuzzing every file format ``ppl-ige`` reads (issue 16): a valid file, mutated, read by its command
exits 0 with valid output or 2 with one ``error:`` line, never a traceback, never past a time bound
set by the input's size.

Mutations of a JSON document: a key dropped or added, a value (anywhere in the tree) replaced by a
wrong type, NaN, Infinity, 1e400, a number as text, a huge list, deep nesting or a 200,000-character
string; the text truncated at a random byte; random bytes; an empty file; non-UTF-8 text; another
top-level type. Mutations of a CSV table: a header column dropped, renamed or added, a cell replaced
(NaN, inf, 1e400, text, empty, 200,000 characters, an open quote), rows duplicated many times, a
BOM, CRLF line ends, truncation, random bytes, empty, non-UTF-8.

The formats: the reaching scene, the parking scene, observed hand positions (reach --observations
and --stream on stdin), the car's recordings (batch park), a user's MJCF model, its targets and
start pose CSVs, a recorded grid-game match (--observe), the BToM data folder's files (in a copy)
and people's judgments CSV (--people).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import harness
from tests.fuzz.harness import assert_contract, examples

_SPECIAL = {
    "__NAN__": "NaN",
    "__INF__": "Infinity",
    "__NINF__": "-Infinity",
    "__BIG__": "1e400",
    "__NBIG__": "-1e400",
}

WILD_JSON = st.one_of(
    st.sampled_from(
        [
            None,
            True,
            False,
            0,
            -1,
            1,
            1.5,
            1e308,
            -1e308,
            1e-320,
            10**30,
            "",
            "120",
            "abc",
            "hand",
            [],
            {},
            [None],
            [[]],
            "__NAN__",
            "__INF__",
            "__NINF__",
            "__BIG__",
            "__NBIG__",
        ]
    ),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=10),
    st.sampled_from(["big_list", "deep", "long_text", "big_dict"]),
)
"""Replacement values; the strings ``__NAN__`` etc. become JSON's non-standard literals, the
names ``big_list``... a 100,000-item list, 100,000-deep nesting, 200,000 characters."""


def _expand(value):
    if value == "big_list":
        return [0.5] * 100_000
    if value == "big_dict":
        return {f"k{i}": i for i in range(50_000)}
    if value == "long_text":
        return "x" * 200_000
    return value


def _dumps(doc) -> str:
    if isinstance(doc, str) and doc == "deep":
        return "[" * 100_000 + "]" * 100_000
    text = json.dumps(doc, allow_nan=True).replace('"deep"', "[" * 100_000 + "]" * 100_000)
    for token, literal in _SPECIAL.items():
        text = text.replace(f'"{token}"', literal)
    return text


def _paths(doc, prefix=()):
    """Every path (keys and indices) into ``doc``, lists sampled to their first 3 items."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:3]):
            yield from _paths(v, prefix + (i,))


def _replace(doc, path, value):
    if not path:
        return value
    doc = json.loads(json.dumps(doc))
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return doc


def _drop(doc, path):
    doc = json.loads(json.dumps(doc))
    node = doc
    for key in path[:-1]:
        node = node[key]
    del node[path[-1]]
    return doc


def mutated_json(doc) -> st.SearchStrategy:
    """Bytes of a mutation of the JSON document ``doc`` (see the module doc)."""
    paths = list(_paths(doc))
    text = _dumps(doc).encode()
    keyed = [p for p in paths if p]
    return st.one_of(
        st.tuples(st.sampled_from(paths), WILD_JSON).map(
            lambda pv: _dumps(_replace(doc, pv[0], _expand(pv[1]))).encode()
        ),
        st.sampled_from(keyed).map(lambda p: _dumps(_drop(doc, p)).encode()),
        st.sampled_from(keyed).map(
            lambda p: _dumps(
                _drop(doc, p) if isinstance(p[-1], int) else _replace(doc, p[:-1] + (f"{p[-1]}_typo",), 1)
            ).encode()
        ),
        st.integers(0, len(text) - 1).map(lambda n: text[:n]),
        st.binary(max_size=200),
        st.sampled_from(
            [
                b"",
                b"\xff\xfe" + text[:50],
                text.replace(b'"', b"\xe9", 1),
                b"null",
                b"[]",
                b"42",
                b'"text"',
                b"\xef\xbb\xbf" + text,
            ]
        ),
    )


WILD_CELL = st.sampled_from(
    [
        "nan",
        "NaN",
        "inf",
        "-inf",
        "1e400",
        "1e308",
        "abc",
        "",
        " ",
        '"',
        '"a,b"',
        "1,2",
        "x" * 200_000,
        "0x1",
        "1_0",
        "-0",
        "\u0661",
    ]
) | st.text(max_size=6).filter(lambda s: "\x00" not in s)


def mutated_csv(text: str) -> st.SearchStrategy:
    """Bytes of a mutation of the CSV table ``text`` (see the module doc)."""
    lines = text.splitlines()
    header, rows = lines[0].split(","), [line.split(",") for line in lines[1:]]

    def cell(args):
        (r, c), value = args
        table = [list(row) for row in rows]
        table[r % len(table)][c % len(header)] = value
        return "\n".join([",".join(header)] + [",".join(row) for row in table]).encode() + b"\n"

    def header_change(args):
        kind, c, name = args
        h = list(header)
        if kind == "drop":
            h.pop(c % len(h))
        elif kind == "rename":
            h[c % len(h)] = name
        else:
            h.append(name)
        return "\n".join([",".join(h)] + lines[1:]).encode() + b"\n"

    raw = text.encode()
    return st.one_of(
        st.tuples(st.tuples(st.integers(0, 99), st.integers(0, 9)), WILD_CELL).map(cell),
        st.tuples(
            st.sampled_from(["drop", "rename", "add"]),
            st.integers(0, 9),
            st.sampled_from(["", "x", "X", " x", "w", "q", header[0]]),
        ).map(header_change),
        st.integers(2, 100_000).map(lambda n: ("\n".join([lines[0]] + lines[1:2] * n) + "\n").encode()),
        st.integers(0, len(raw) - 1).map(lambda n: raw[:n]),
        st.binary(max_size=200),
        st.sampled_from(
            [
                b"",
                b"\n",
                b"\xef\xbb\xbf" + raw,
                raw.replace(b"\n", b"\r\n"),
                b"\xff\xfe" + raw,
                raw.replace(b",", b";"),
                raw.replace(b",", b"\t"),
                raw + b"1,2,3,4,5\n",
            ]
        ),
    )


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """The valid files every property mutates one of."""
    d = tmp_path_factory.mktemp("fuzz_files")
    (d / "scene.json").write_text(json.dumps(harness.reach_scene(20)))
    (d / "lot.json").write_text(json.dumps(harness.park_scene()))
    gym = Path(__import__("gymnasium").__file__).parent / "envs" / "mujoco" / "assets" / "reacher.xml"
    shutil.copy(gym, d / "reacher.xml")
    (d / "targets.csv").write_text("x,y,z\n0.15,0.05,0.01\n0.0,0.15,0.01\n-0.1,0.1,0.01\n0.12,-0.08,0.01\n")
    (d / "start.csv").write_text("joint1\n0.5\n")
    harness.copy_btom_data(d / "btom")
    return {
        "dir": d,
        "scene": str(d / "scene.json"),
        "lot": str(d / "lot.json"),
        "reacher": str(d / "reacher.xml"),
        "targets": str(d / "targets.csv"),
        "start": str(d / "start.csv"),
        "btom": d / "btom",
        "match": json.loads(harness.recorded_match(2)),
    }


_counter = iter(range(10**9))


def write(base, name: str, content: bytes) -> str:
    """``content`` in a fresh file ``name`` (a new folder per draw, so no draw sees another's file)."""
    folder = base["dir"] / f"draw{next(_counter)}"
    folder.mkdir()
    path = folder / name
    path.write_bytes(content)
    return str(path)


def check(argv, files=(), stdin=None):
    """Run ``argv`` and assert the contract (see the harness)."""
    result = harness.run(argv, files=files, stdin=stdin)
    assert_contract(result, json_output="--json" in argv)
    return result


@given(data=st.data())
@settings(max_examples=examples(14))
def test_reach_scene_file(base, data):
    """reach --scene: a mutated reaching scene (20 frames)."""
    content = data.draw(mutated_json(harness.reach_scene(20)))
    path = write(base, "scene.json", content)
    check(["reach", "--scene", path, "--timing", "fixed", "--json"], files=[path])


@given(data=st.data())
@settings(max_examples=examples(10))
def test_park_scene_file(base, data):
    """park --scene: a mutated parking-lot scene (90 frames)."""
    content = data.draw(mutated_json(harness.park_scene()))
    path = write(base, "lot.json", content)
    check(["park", "--scene", path, "--timing", "fixed", "--json"], files=[path])


@given(data=st.data())
@settings(max_examples=examples(6))
def test_observations_csv(base, data):
    """reach --observations: mutated observed hand positions (x,y,z)."""
    path = write(base, "hand.csv", data.draw(mutated_csv(harness.hand_csv(10))))
    check(
        ["reach", "--scene", base["scene"], "--observations", path, "--timing", "fixed", "--json"],
        files=[base["scene"], path],
    )


@given(data=st.data())
@settings(max_examples=examples(3))
def test_stream_on_stdin(base, data):
    """reach --stream -: mutated frames on standard input (one JSON line a frame, or one error line)."""
    content = data.draw(mutated_csv(harness.hand_csv(6)))
    stdin = content.decode("utf-8", "replace")
    result = check(
        ["reach", "--scene", base["scene"], "--stream", "-", "--timing", "fixed"],
        stdin=stdin,
        files=[base["scene"]],
    )
    if result.status == 0:
        for line in result.out.splitlines():
            assert harness.parse_json_object(line) is not None, (
                f"not one JSON object a line\n{result.describe()}"
            )


@given(data=st.data())
@settings(max_examples=examples(4))
def test_batch_park_recordings(base, data):
    """batch park: a folder with one mutated car recording (a bad file is a row with its error)."""
    path = write(base, "drive.csv", data.draw(mutated_csv(harness.car_csv(5))))
    out = str(Path(path).parent / "out.csv")
    check(
        [
            "batch",
            "park",
            "--workers",
            "0",
            "--scene",
            base["lot"],
            "--observations",
            str(Path(path).parent),
            "--timing",
            "fixed",
            "--out",
            out,
            "--json",
        ],
        files=[path, base["lot"]],
    )


@given(data=st.data(), which=st.sampled_from(["targets", "start", "mjcf"]))
@settings(max_examples=examples(8))
def test_mjcf_files(base, data, which):
    """reach --mjcf: a mutated targets CSV, start-pose CSV or MJCF model."""
    files = {"targets": base["targets"], "start": base["start"], "mjcf": base["reacher"]}
    original = Path(files[which]).read_text()
    if which == "mjcf":
        raw = original.encode()
        content = data.draw(
            st.one_of(
                st.integers(0, len(raw) - 1).map(lambda n: raw[:n]),
                st.binary(max_size=200),
                st.sampled_from([b"", b"<mujoco/>", b"\xff\xfe" + raw, b"<mujoco>" * 20000]),
            )
        )
        name = "reacher.xml"
    else:
        content = data.draw(mutated_csv(original))
        name = which + ".csv"
    files[which] = write(base, name, content)
    check(
        [
            "reach",
            "--mjcf",
            files["mjcf"],
            "--site",
            "fingertip",
            "--targets",
            files["targets"],
            "--start",
            files["start"],
            "--horizon",
            "30",
            "--json",
        ],
        files=list(files.values()),
    )


@given(data=st.data())
@settings(max_examples=examples(14))
def test_recorded_match(base, data):
    """grid-game --observe: a mutated recorded match."""
    path = write(base, "match.json", data.draw(mutated_json(base["match"])))
    check(["grid-game", "A", "--observe", path, "--json"], files=[path])


BTOM_FILES = ["exp1_stimuli.json", "exp2_stimuli.json", "exp1_percepts.json"]


@given(data=st.data(), name=st.sampled_from(BTOM_FILES))
@settings(max_examples=examples(14))
def test_btom_data_files(base, data, name):
    """food-trucks --data: a copy of the BToM data with one file mutated (Experiment 1 or 2)."""
    doc = json.loads((base["btom"] / name).read_text())
    content = data.draw(mutated_json(doc))
    folder = base["dir"] / f"btom{next(_counter)}"
    shutil.copytree(base["btom"], folder)
    (folder / name).write_bytes(content)
    argv = ["food-trucks", "--data", str(folder), "--scenario", "4", "--json"]
    if name.startswith("exp2"):
        argv[4:4] = ["--experiment", "2"]
    check(argv, files=[folder])


@given(data=st.data())
@settings(max_examples=examples(4))
def test_people_csv(base, data):
    """food-trucks --compare-people --people: mutated judgments (Experiment 2, 3 subjects)."""
    path = write(base, "people.csv", data.draw(mutated_csv(harness.people_csv(2))))
    check(
        [
            "food-trucks",
            "--data",
            str(base["btom"]),
            "--experiment",
            "2",
            "--compare-people",
            "--people",
            path,
            "--boot",
            "5",
            "--json",
        ],
        files=[path],
    )


@given(data=st.data())
@settings(max_examples=examples(4))
def test_data_folder_layout(base, data):
    """food-trucks --data: a folder missing a file, with a folder where a file should be, or unreadable."""
    folder = base["dir"] / f"btom{next(_counter)}"
    shutil.copytree(base["btom"], folder)
    name = data.draw(st.sampled_from(BTOM_FILES + ["exp2_people.csv"]))
    kind = data.draw(st.sampled_from(["missing", "folder", "unreadable"]))
    (folder / name).unlink()
    if kind == "folder":
        (folder / name).mkdir()
    elif kind == "unreadable":
        (folder / name).write_text("{}")
        (folder / name).chmod(0)
    experiment = "2" if name.startswith("exp2") else "1"
    argv = ["food-trucks", "--data", str(folder), "--experiment", experiment, "--json"]
    if name == "exp2_people.csv":
        argv += ["--compare-people", "--boot", "5"]
    check(argv, files=[folder])
