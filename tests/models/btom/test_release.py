"""Converting the authors' release (clbaker/BToM) into the project's JSON files: the result
equals the JSON the project reads, loads through the same loader, the release is checked
against its checksums, and a failing write leaves nothing behind."""

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from ppl_ige.models.btom.data import EXP1_FILES, EXP2_FILES, load_exp1, load_exp2
from ppl_ige.models.btom.data.release import (
    EXP1_RESULTS_MAT,
    PERCEPTS_MAT,
    RELEASE_SHA256,
    STIMULI_MAT,
    check_release,
    convert_exp1,
    convert_exp2,
    write_converted,
)

RELEASE_DIR = Path(os.environ.get("PPL_IGE_BTOM_RELEASE", "/nonexistent"))
REFERENCE_DIR = Path(os.environ.get("PPL_IGE_BTOM_REFERENCE", "/nonexistent"))
RTOL, ATOL = 1e-9, 1e-12

needs_release = pytest.mark.skipif(
    not (RELEASE_DIR / STIMULI_MAT).is_file(),
    reason=f"the BToM release (clbaker/BToM data files) is not at {RELEASE_DIR}; set $PPL_IGE_BTOM_RELEASE")
needs_reference = pytest.mark.skipif(
    not (REFERENCE_DIR / EXP1_FILES[0]).is_file(),
    reason=f"the project's BToM JSON files are not at {REFERENCE_DIR}; set $PPL_IGE_BTOM_REFERENCE")


def _assert_same(got, want, where="") -> float:
    """Assert ``got`` has ``want``'s keys, nesting, list lengths and leaf types, numbers within
    RTOL/ATOL; return the largest absolute difference of the numbers."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and list(got) == list(want), f"{where}: keys {list(got)} != {list(want)}"
        return max((_assert_same(got[k], want[k], f"{where}.{k}") for k in want), default=0.0)
    if isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{where}: not a list of {len(want)}"
        pairs = enumerate(zip(got, want))
        return max((_assert_same(g, w, f"{where}[{i}]") for i, (g, w) in pairs), default=0.0)
    assert type(got) is type(want), f"{where}: {type(got).__name__} != {type(want).__name__}"
    if isinstance(want, (int, float)) and not isinstance(want, bool):
        assert np.isclose(got, want, rtol=RTOL, atol=ATOL), f"{where}: {got} != {want}"
        return abs(got - want)
    assert got == want, f"{where}: {got!r} != {want!r}"
    return 0.0


def _reference(name: str):
    with open(REFERENCE_DIR / name) as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def exp1():
    return convert_exp1(RELEASE_DIR)


@pytest.fixture
def release_copy(tmp_path):
    """A copy of just the release files the conversion reads, for a test to break."""
    root = tmp_path / "release"
    for name in RELEASE_SHA256:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(RELEASE_DIR / name, root / name)
    return root


@needs_release
@needs_reference
@pytest.mark.parametrize("name", EXP1_FILES)
def test_exp1_conversion_equals_the_projects_json(exp1, name):
    assert list(exp1) == list(EXP1_FILES)
    assert _assert_same(exp1[name], _reference(name), name) <= ATOL


@needs_release
@needs_reference
def test_exp2_reference_conversion_equals_the_projects_json():
    converted = convert_exp2(RELEASE_DIR)
    assert list(converted) == list(EXP2_FILES)
    assert _assert_same(converted[EXP2_FILES[1]], _reference(EXP2_FILES[1]), EXP2_FILES[1]) <= ATOL


@needs_release
@needs_reference
def test_written_files_load_as_the_reference_does(exp1, tmp_path):
    dest = write_converted({**exp1, **convert_exp2(RELEASE_DIR)}, tmp_path / "btom")
    ours, theirs = load_exp1(dest), load_exp1(REFERENCE_DIR)
    for field in ("stimuli", "percepts", "reference"):
        _assert_same(getattr(ours, field), getattr(theirs, field), field)
    assert ours.analysed_ids == theirs.analysed_ids
    assert ours.reference_predictions("btom", 2.5) == theirs.reference_predictions("btom", 2.5)
    assert load_exp2(dest).reference == load_exp2(REFERENCE_DIR).reference


@needs_release
def test_release_copy_passes_the_check(release_copy):
    assert check_release(release_copy) == release_copy


@needs_release
@pytest.mark.parametrize("name", [STIMULI_MAT, EXP1_RESULTS_MAT["no_cost"]])
def test_one_changed_byte_fails_naming_the_file(release_copy, name):
    path = release_copy / name
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=f"{re.escape(name)} .*does not match its SHA-256") as info:
        convert_exp1(release_copy)
    assert "\n" not in str(info.value)


@needs_release
def test_a_missing_file_fails_naming_it(release_copy):
    (release_copy / PERCEPTS_MAT).unlink()
    with pytest.raises(ValueError, match=f"{re.escape(PERCEPTS_MAT)} is missing"):
        check_release(release_copy)


def test_an_empty_directory_is_not_the_release(tmp_path):
    with pytest.raises(ValueError, match="is not the BToM release"):
        check_release(tmp_path)


def test_a_failing_write_leaves_no_destination(tmp_path):
    dest = tmp_path / "btom"
    with pytest.raises(TypeError):
        write_converted({"a.json": {"x": 1}, "b.json": {"x": object()}}, dest)
    assert not dest.exists()
    assert list(tmp_path.iterdir()) == []


def test_a_failing_write_keeps_the_old_destination(tmp_path):
    dest = write_converted({"a.json": [1, 2]}, tmp_path / "btom")
    with pytest.raises(TypeError):
        write_converted({"a.json": [3], "b.json": {1, 2}}, dest)
    assert [p.name for p in dest.iterdir()] == ["a.json"]
    assert json.loads((dest / "a.json").read_text()) == [1, 2]
    assert [p.name for p in tmp_path.iterdir()] == ["btom"]


def test_a_second_write_replaces_the_first(tmp_path):
    dest = write_converted({"a.json": [1], "b.json": [2]}, tmp_path / "btom")
    write_converted({"a.json": [3]}, dest)
    assert [p.name for p in dest.iterdir()] == ["a.json"]
    assert json.loads((dest / "a.json").read_text()) == [3]
    assert [p.name for p in tmp_path.iterdir()] == ["btom"]
