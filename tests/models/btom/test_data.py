"""The BToM data loader: one directory lookup and one JSON reader for both experiments, with
one-line errors naming the file."""

import json
import shutil

import pytest

from ppl_ige.models.btom.data import (
    EXP1_FILES,
    EXP2_FILES,
    DataNotFound,
    find_data_dir,
    load_exp1,
    load_exp2,
    read_json,
    user_data_dir,
)


@pytest.fixture
def copy_of_data(tmp_path):
    """A copy of the data directory that a test may break."""
    source, copy = find_data_dir(), tmp_path / "copy"
    copy.mkdir()
    for name in EXP1_FILES + EXP2_FILES:
        shutil.copy(source / name, copy / name)
    return copy


def test_both_experiments_load_from_one_directory():
    one, two = load_exp1(), load_exp2()
    assert one.directory == two.directory == find_data_dir()
    assert len(one.scenarios) == 78 and len(one.analysed_ids) == 73
    assert len(two.stimuli["scenarios"]) == 19


@pytest.mark.parametrize("load,name", [(load_exp1, f) for f in EXP1_FILES]
                         + [(load_exp2, f) for f in EXP2_FILES])
def test_a_missing_file_is_named(copy_of_data, load, name):
    (copy_of_data / name).unlink()
    with pytest.raises(DataNotFound) as err:
        load(copy_of_data)
    message = str(err.value)
    assert str(copy_of_data / name) in message and "is missing" in message and "\n" not in message


@pytest.mark.parametrize("load,name", [(load_exp1, EXP1_FILES[1]), (load_exp2, EXP2_FILES[0])])
def test_a_truncated_file_is_named(copy_of_data, load, name):
    path = copy_of_data / name
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError) as err:
        load(copy_of_data)
    message = str(err.value)
    assert str(path) in message and "not valid JSON" in message and "\n" not in message
    assert not isinstance(err.value, json.JSONDecodeError)


def test_read_json_reads_what_json_reads(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"a": [1, 2.5, "b"]}')
    assert read_json(path) == {"a": [1, 2.5, "b"]}
    with pytest.raises(DataNotFound, match=r"y\.json is missing \(a test needs it\)$"):
        read_json(tmp_path / "y.json", "a test needs it")


def test_directory_lookup_order(tmp_path, monkeypatch, copy_of_data):
    assert (find_data_dir() / "exp1_stimuli.json").is_file()
    with pytest.raises(DataNotFound, match="--data"):
        find_data_dir(tmp_path / "empty")
    monkeypatch.setenv("PPL_IGE_DATA", str(tmp_path / "empty"))
    with pytest.raises(DataNotFound, match="PPL_IGE_DATA"):
        find_data_dir()
    home = tmp_path / "home"
    monkeypatch.delenv("PPL_IGE_DATA")
    monkeypatch.setenv("XDG_DATA_HOME", str(home))
    assert user_data_dir() == home / "ppl_ige" / "btom"
    with pytest.raises(DataNotFound, match="ppl-ige data fetch") as err:
        find_data_dir()
    assert str(user_data_dir()) in str(err.value) and "\n" not in str(err.value)
    shutil.copytree(copy_of_data, user_data_dir())
    assert find_data_dir() == user_data_dir().resolve()
    assert find_data_dir(copy_of_data) == copy_of_data.resolve()


def test_the_library_does_not_look_beside_the_repository(monkeypatch, tmp_path):
    """With neither --data nor $PPL_IGE_DATA and an empty user directory, the data are not found,
    although the test session's data folder exists (the library never guesses a path)."""
    monkeypatch.delenv("PPL_IGE_DATA", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DataNotFound):
        load_exp1()


def test_reference_predictions_by_model_name():
    one, two = load_exp1(), load_exp2()
    by_file = one.reference["models"]["true_belief"]["desire"][one.reference["beta_values"].index(2.5)]
    assert one.reference_predictions("true-belief", 2.5)["desire"] == by_file
    assert one.reference_predictions("true_belief", 2.5)["desire"] == by_file
    grid = two.reference_predictions("no-cost", 1.5)
    assert len(grid) == 19 and all(len(row) == 6 for row in grid)
    assert grid == two.reference["models"]["no_cost"][two.reference["beta_values"].index(1.5)]
    for data in (one, two):
        with pytest.raises(KeyError, match="no reference predictions at beta 2.6"):
            data.reference_predictions("btom", 2.6)
