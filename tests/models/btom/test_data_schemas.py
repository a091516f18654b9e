"""The BToM data files' schemas (:mod:`ppl_ige.models.btom.data.checks`): the real files pass,
and a file that is truncated, has a key missing, a value of the wrong type or out of range, NaN
or a list cut short is refused whole, before any work, in one line naming the file and the
field, also through the ``ppl-ige food-trucks`` command."""

import json
import math
import os
import shutil
import time
from pathlib import Path

import pytest

from ppl_ige.models.btom.data import EXP1_FILES, EXP2_FILES, find_data_dir, load_exp1, load_exp2, read_json
from ppl_ige.models.btom.data.checks import check_cross_references
from ppl_ige.models.btom.data.schemas import DATA_FILE_SCHEMAS, FULL_DATA_FILE_SCHEMAS
from ppl_ige.validation import InputFileError
from ppl_ige.validation.json_files import check_document

FILES = EXP1_FILES + EXP2_FILES
BIG_ARRAY_FILES = ("exp1_percepts.json", "exp1_reference_predictions.json", "exp2_reference_predictions.json")


def _reference_dir() -> Path:
    folder = os.environ.get("PPL_IGE_BTOM_REFERENCE")
    if not folder or not Path(folder).is_dir():
        pytest.skip("PPL_IGE_BTOM_REFERENCE (the project's converted BToM JSON) is not available")
    return Path(folder)


@pytest.fixture
def reference_dir() -> Path:
    return _reference_dir()


@pytest.fixture
def broken(tmp_path, reference_dir):
    """A copy of the reference folder that a test may break."""
    copy = tmp_path / "btom"
    copy.mkdir()
    for name in FILES:
        shutil.copy(reference_dir / name, copy / name)
    return copy


def _one_line_naming(err, path: Path, *parts: str) -> str:
    message = str(err.value)
    assert isinstance(err.value, ValueError) and not isinstance(err.value, json.JSONDecodeError)
    assert "\n" not in message, message
    assert str(path) in message, message
    for part in parts:
        assert part in message, message
    return message


# ------------------------------------------------------------------------------------------------
# The real files
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", FILES)
def test_the_reference_files_pass(reference_dir, name):
    document = read_json(reference_dir / name)
    check_document(document, FULL_DATA_FILE_SCHEMAS[name], name)  # the per-number schema too


def test_the_session_data_pass():
    """The files the models read in this session (a converted release, with the motion heuristic,
    or the reference folder) pass, and load as both experiments."""
    folder = find_data_dir()
    for name in DATA_FILE_SCHEMAS:
        if (folder / name).is_file():
            document = read_json(folder / name)
            check_document(document, FULL_DATA_FILE_SCHEMAS[name], name)
    assert len(load_exp1(folder).scenarios) == 78
    assert len(load_exp2(folder).stimuli["scenarios"]) == 19


def test_the_stimuli_built_in_code_pass():
    """:func:`.data.cart_stimuli.exp2_stimuli` (written as ``exp2_stimuli.json`` on a user's machine)
    is of the format."""
    from ppl_ige.models.btom.data.cart_stimuli import exp2_stimuli

    document = json.loads(json.dumps(exp2_stimuli()))
    check_document(document, DATA_FILE_SCHEMAS["exp2_stimuli.json"], "exp2_stimuli()")
    check_cross_references("exp2_stimuli.json", document)


def test_checking_the_files_is_fast(reference_dir):
    """All five files read and checked in well under a second (the lean schemas: numpy checks the
    big arrays; the per-number schema took about 0.5 s on the reference predictions alone)."""
    for name in FILES:
        read_json(reference_dir / name)  # the validators are built once
    start = time.process_time()             # CPU time: the wall time of a loaded machine is not the code's
    for name in FILES:
        read_json(reference_dir / name)
    assert time.process_time() - start < 2.0  # about 0.25 s


# ------------------------------------------------------------------------------------------------
# Truncated files
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5, 0.9, 1.0])
def test_a_truncated_file_is_named(broken, name, fraction):
    path = broken / name
    text = path.read_text().rstrip()
    cut = max(1, min(len(text) - 1, int(len(text) * fraction)))
    path.write_text(text[:cut])
    with pytest.raises(ValueError) as err:
        read_json(path)
    _one_line_naming(err, path, "not valid JSON", "line ")


# ------------------------------------------------------------------------------------------------
# Documents that are still JSON but not of the format
# ------------------------------------------------------------------------------------------------


def _delete(*keys):
    def change(d):
        for k in keys[:-1]:
            d = d[k]
        del d[keys[-1]]
    return change


def _set(value, *keys):
    def change(d):
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value(d[keys[-1]]) if callable(value) else value
    return change


# (file, change, the field the message names, what else it says, in the big arrays' schemas)
CORRUPTIONS = [
    # exp1_stimuli.json
    ("exp1_stimuli.json", _delete("scenarios", 3, "path_xy"), "scenarios[3]", "missing key 'path_xy'"),
    ("exp1_stimuli.json", _set(["1", 3], "scenarios", 0, "path_xy", 2), "scenarios[0].path_xy[2]", "'1'"),
    ("exp1_stimuli.json", _set("2", "scenarios", 0, "true_world"), "scenarios[0].true_world", "'2'"),
    ("exp1_stimuli.json", _set("15x5", "grid_size_xy"), "grid_size_xy", "'15x5'"),
    ("exp1_stimuli.json", _set(lambda v: v[:2], "world_sets", 0), "world_sets[0]", "3 worlds"),
    ("exp1_stimuli.json", _set([], "scenarios"), "scenarios", "1..1000 scenarios"),
    ("exp1_stimuli.json", _set(4, "scenarios", 5, "world_set"), "scenarios[5].world_set", "1..3"),
    ("exp1_stimuli.json", _set([16, 2], "scenarios", 1, "path_xy", 1), "scenarios[1].path_xy[1]", "15x5"),
    ("exp1_stimuli.json", _set(lambda v: v[:-1], "scenarios", 2, "path_index"), "scenarios[2].path_index",
     "path_xy"),
    ("exp1_stimuli.json", _set(1, "scenarios", 7, "id"), "scenarios[7].id", "again"),
    ("exp1_stimuli.json", _set([2, 4], "world_sets", 1, 2, "obst_pose"), "world_sets[1][2]", "walls"),
    ("exp1_stimuli.json", _set(True, "scenarios", 0, "extra"), "scenarios[0]", "unknown key 'extra'"),
    # exp1_percepts.json
    ("exp1_percepts.json", _delete("world_sets"), "missing key 'world_sets'", ""),
    ("exp1_percepts.json", _set(lambda v: v[:2], "world_sets", 1, 2, 5), "world_sets[1][2][5]", "3"),
    ("exp1_percepts.json", _set("0", "world_sets", 0, 0, 0, 0), "world_sets[0][0][0][0]", "'0'"),
    ("exp1_percepts.json", _set(1.5, "world_sets", 2, 3, 10, 1), "world_sets[2][3][10][1]", "1.5"),
    ("exp1_percepts.json", _set(lambda v: v[:3], "world_sets", 0), "world_sets[0]", "4"),
    ("exp1_percepts.json", _set(lambda v: v[:-1], "world_sets", 0, 1), "world_sets[0][1]", "75"),
    ("exp1_percepts.json", _set(0.75, "world_sets", 0, 0, 20, 0), "world_sets[0]", "sum"),
    # exp1_reference_predictions.json
    ("exp1_reference_predictions.json", _set(lambda v: v[:-1], "models", "btom", "desire", 4, 7),
     "models.btom.desire[4][7]", "3"),
    ("exp1_reference_predictions.json", _set(lambda v: v[:-1], "models", "btom", "desire", 4),
     "models.btom.desire[4]", "77"),
    ("exp1_reference_predictions.json", _set(None, "models", "no_cost", "belief", 0, 0, 1),
     "models.no_cost.belief[0][0][1]", "None"),
    ("exp1_reference_predictions.json", _set("4.5", "models", "btom", "desire", 3, 2, 0),
     "models.btom.desire[3][2][0]", "'4.5'"),
    ("exp1_reference_predictions.json", _set(1.7, "models", "true_belief", "belief", 19, 77, 2),
     "models.true_belief.belief[19][77][2]", "1.7"),
    ("exp1_reference_predictions.json", _delete("models", "true_belief"), "models",
     "missing key 'true_belief'"),
    ("exp1_reference_predictions.json", _set(lambda v: v[:-1], "beta_values"), "models.btom.desire",
     "one a beta"),
    ("exp1_reference_predictions.json", _set(0.9, "models", "btom", "belief", 0, 5, 0),
     "models.btom.belief[0][5]", "sum"),
    # exp2_stimuli.json
    ("exp2_stimuli.json", _delete("scenarios", 2, "path_states"), "scenarios[2]",
     "missing key 'path_states'"),
    ("exp2_stimuli.json", _set("yes", "worlds", 3, "open", "A"), "worlds[3].open.A", "'yes'"),
    ("exp2_stimuli.json", _set(lambda v: v[:23], "worlds"), "worlds", "24 worlds"),
    ("exp2_stimuli.json", _set([1], "actions", 1, "dxdy"), "actions[1].dxdy", "a move"),
    ("exp2_stimuli.json", _set(5, "agent_priors", "priors", 4, "dist", 0), "agent_priors.priors[4].dist[0]",
     "5"),
    ("exp2_stimuli.json", _set(lambda v: v[:-1], "agent_priors", "priors", 2, "dist"),
     "agent_priors.priors[2].dist", "24"),
    ("exp2_stimuli.json", _delete("discount"), "missing key 'discount'", ""),
    ("exp2_stimuli.json", _set(lambda v: v[:-1], "presentation_order", "csv_row_of_model_scenario"),
     "presentation_order.csv_row_of_model_scenario", "1..19"),
    ("exp2_stimuli.json", _set(8, "scenarios", 4, "path_states", 2), "scenarios[4].path_states[2]",
     "free cell"),
    ("exp2_stimuli.json", _set(lambda v: v[:-1], "scenarios", 6, "actions"), "scenarios[6].actions",
     "actions and labels"),
    ("exp2_stimuli.json", _set(0.5, "agent_priors", "priors", 3, "dist", 0), "agent_priors.priors[3].dist",
     "sum"),
    # exp2_reference_predictions.json
    ("exp2_reference_predictions.json", _set(lambda v: v[:5], "models", "btom", 3, 7), "models.btom[3][7]",
     "6"),
    ("exp2_reference_predictions.json", _set(lambda v: v[:10], "models", "no_cost"), "models.no_cost", "20"),
    ("exp2_reference_predictions.json", _set("0.1", "models", "true_belief", 0, 0, 0),
     "models.true_belief[0][0][0]", "'0.1'"),
    ("exp2_reference_predictions.json", _delete("beta_values"), "missing key 'beta_values'", ""),
    ("exp2_reference_predictions.json", _set(-0.2, "models", "btom", 1, 1, 1), "models.btom[1][1][1]",
     "-0.2"),
    ("exp2_reference_predictions.json", _set({}, "models", "btom"), "models.btom", "got an object"),
]


@pytest.mark.parametrize("name,change,field,also", CORRUPTIONS,
                         ids=[f"{c[0]}:{c[2]}" for c in CORRUPTIONS])
def test_a_document_not_of_the_format_is_refused_naming_the_field(broken, name, change, field, also):
    path = broken / name
    document = json.loads(path.read_text())
    change(document)
    path.write_text(json.dumps(document))
    with pytest.raises(ValueError) as err:
        read_json(path)
    message = _one_line_naming(err, path, field, also)
    assert message.startswith(f"data file {path}: "), message


@pytest.mark.parametrize("name,change,field,also", [c for c in CORRUPTIONS if c[0] in BIG_ARRAY_FILES],
                         ids=[f"{c[0]}:{c[2]}" for c in CORRUPTIONS if c[0] in BIG_ARRAY_FILES])
def test_the_lean_and_the_full_schemas_refuse_alike(reference_dir, name, change, field, also):
    """What the lean schema and numpy refuse, the per-number schema (and the same cross checks)
    refuses too, at the same field."""
    document = json.loads((reference_dir / name).read_text())
    change(document)
    with pytest.raises(InputFileError) as err:
        check_document(document, FULL_DATA_FILE_SCHEMAS[name], name)
        check_cross_references(name, document)
    assert field in str(err.value)


@pytest.mark.parametrize("name", FILES)
def test_nan_and_repeated_keys_are_refused(broken, name):
    path = broken / name
    text = path.read_text()
    document = json.loads(text)
    key = next(k for k, v in document.items() if isinstance(v, (list, dict)))
    path.write_text(json.dumps({**document, key: math.nan}))
    with pytest.raises(ValueError) as err:
        read_json(path)
    _one_line_naming(err, path, "NaN")
    path.write_text(text.replace("{", '{"x": 1, "x": 2, ', 1))
    with pytest.raises(ValueError) as err:
        read_json(path)
    _one_line_naming(err, path, "'x' appears twice")


# ------------------------------------------------------------------------------------------------
# Through the command
# ------------------------------------------------------------------------------------------------


def _truncate(path: Path) -> None:
    text = path.read_text()
    path.write_text(text[: len(text) // 3])


def _mistype(path: Path) -> None:
    document = json.loads(path.read_text())
    document["scenarios"][0]["path_xy"][1] = "1,2"  # a cell written as text
    path.write_text(json.dumps(document))


@pytest.mark.parametrize("name,change,extra,field", [
    ("exp1_stimuli.json", _truncate, [], "not valid JSON"),
    ("exp1_stimuli.json", _mistype, [], 'scenarios[0].path_xy[1]: expected a cell [x, y] or "FINISHED"'),
    ("exp2_stimuli.json", _truncate, ["--experiment", "2"], "not valid JSON"),
])
def test_the_command_reports_one_line(broken, capsys, name, change, extra, field):
    from ppl_ige.models.cli import main

    change(broken / name)
    status = main(["food-trucks", "--data", str(broken), "--scenario", "1", "--json", *extra])
    out, err = capsys.readouterr()
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in err, err
    assert str(broken / name) in lines[0] and field in lines[0], err
    assert out == ""
