"""Issue 16's 93 unusual inputs (``bad_inputs.py``), each with the outcome the issue demands: exit 2
with one ``error:`` line naming the field or limit, or exit 0 with valid output; never a traceback,
never past the harness's time bound (``tests/fuzz/harness.py``)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from tests.fuzz import harness
from tests.models.bad_inputs import CASES

TIMING_KEYS = {"timing_s", "wall_s", "s_per_item", "seconds"}
"""JSON keys holding wall times, left out when a repeated run's output is compared."""


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """The valid files the cases name by placeholder."""
    d = tmp_path_factory.mktemp("bad_inputs")
    files = {
        "scene": ("scene.json", json.dumps(harness.reach_scene(20))),
        "lot": ("lot.json", json.dumps(harness.park_scene())),
        "hand": ("hand.csv", harness.hand_csv(10)),
        "people": ("people.csv", harness.people_csv(2)),
        "match": ("match.json", harness.recorded_match(2)),
        "targets": ("targets.csv", "x,y,z\n0.15,0.05,0.01\n0.0,0.15,0.01\n-0.1,0.1,0.01\n0.12,-0.08,0.01\n"),
        "start": ("start.csv", "joint1\n0.5\n"),
    }
    paths = {}
    for key, (name, text) in files.items():
        (d / name).write_text(text)
        paths[key] = str(d / name)
    gym = Path(__import__("gymnasium").__file__).parent / "envs" / "mujoco" / "assets" / "reacher.xml"
    shutil.copy(gym, d / "reacher.xml")
    paths["reacher"] = str(d / "reacher.xml")
    return paths


def _content(name: str, content, data: Path, match: str):
    """A case's file content, with the ``TRUNCATE:``, ``SET:`` and ``MATCH-TRUNCATE:`` forms made."""
    if not isinstance(content, str):
        return content
    if content.startswith("MATCH-TRUNCATE:"):
        return match[: int(content.split(":")[1])]
    original = data / Path(name).name
    if content.startswith("TRUNCATE:"):
        return original.read_text()[: int(content.split(":")[1])]
    if content.startswith("SET:"):
        key, value = content[4:].split("=", 1)
        doc = json.loads(original.read_text())
        doc[key] = json.loads(value)
        return json.dumps(doc)
    return content


def prepare(case, shared, tmp: Path):
    """The case's argv and stdin with placeholders filled, its files written; the input files."""
    data = tmp / "data"
    if "{data}" in json.dumps([case.argv, list(case.files)]):
        harness.copy_btom_data(data)
    names = {**shared, "tmp": str(tmp), "data": str(data)}

    def fill(text: str) -> str:
        for key, value in names.items():
            text = text.replace("{" + key + "}", value)
        return text

    inputs = []
    match = Path(shared["match"]).read_text()
    for name, content in case.files.items():
        path = Path(fill(name if name.startswith("{") else "{tmp}/" + name))
        if name.endswith("/"):
            path.mkdir(parents=True, exist_ok=True)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        content = _content(name, content, data, match)
        path.write_bytes(content.encode() if isinstance(content, str) else content)
        inputs.append(str(path))
    for name, mode in case.modes.items():
        Path(fill("{tmp}/" + name)).chmod(mode)
    if data.exists():
        inputs.append(str(data))
    argv = [fill(a) for a in case.argv]
    return argv, (fill(case.stdin) if case.stdin is not None else None), inputs, fill


def _without_timings(obj):
    if isinstance(obj, dict):
        return {k: _without_timings(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [_without_timings(v) for v in obj]
    return obj


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case, shared, tmp_path):
    """The case's outcome: the demanded exit status, one ``error:`` line with its text (or valid output),
    within the time bound."""
    if case.modes and hasattr(os, "geteuid") and os.geteuid() == 0:
        pytest.skip("running as root: file permissions do not stop reading")
    argv, stdin, inputs, fill = prepare(case, shared, tmp_path)
    result = harness.run(argv, files=inputs, stdin=stdin, hard_factor=1.2)
    why = result.describe()
    assert result.traceback is None, f"an exception escaped main():\n{result.traceback}\n{why}"
    cpu = result.cpu_seconds  # the bound is on CPU time: wall time on a loaded machine is 2-3x it
    assert cpu <= result.bound, f"worked {cpu:.1f} s of CPU, over its bound\n{why}"
    kind, text = case.expect
    if kind == "error":
        assert result.status == 2, f"expected exit 2\n{why}"
        lines = harness.error_lines(result)
        assert len(lines) == 1 and lines[0].startswith("error: "), f"expected one 'error: ' line\n{why}"
        texts = (text,) if isinstance(text, str) else text
        assert any(t.lower() in lines[0].lower() for t in texts), f"the error line lacks {texts}\n{why}"
        if case.not_contains:
            assert case.not_contains not in lines[0], f"the error line contains {case.not_contains!r}\n{why}"
        assert "not enough memory for this input" not in lines[0], f"unbounded allocation, not refused\n{why}"
        return
    assert result.status == 0, f"expected exit 0\n{why}"
    assert "Traceback" not in result.err, why
    if "--json" in argv:
        assert harness.parse_json_object(result.out) is not None, f"--json: not one JSON object\n{why}"
    if case.out_contains:
        assert fill(case.out_contains) in result.out, f"stdout lacks {fill(case.out_contains)!r}\n{why}"
    if case.repeat:
        again = harness.run(argv, files=inputs, stdin=stdin, hard_factor=1.2)
        assert again.status == 0, again.describe()
        if "--json" in argv:
            first, second = (_without_timings(json.loads(r.out)) for r in (result, again))
            assert first == second, "two runs with the same input and seed differ"
        else:
            assert result.out == again.out, "two runs with the same input and seed differ"
