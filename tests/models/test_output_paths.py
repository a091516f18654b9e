"""Files a command writes are checked before any work: the printed path is the written one."""

import os

import pytest

from ppl_ige.models.cli import main
from ppl_ige.models.common.cli_support import output_file


def one_line_error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


def test_the_suffix_is_added_and_the_written_path_is_the_printed_one(capsys, tmp_path):
    target = tmp_path / "reach"                                          # no suffix
    assert main(["reach", "--target", "0,1", "--plot", str(target)]) == 0
    out = capsys.readouterr().out
    assert f"figure: {target}.png" in out
    assert (tmp_path / "reach.png").stat().st_size > 10_000 and not target.exists()


@pytest.mark.parametrize("name, message", [
    ("", "needs a file name"),
    ("{tmp}", "is a directory, not a file to write"),
    ("{tmp}/missing/fig.png", "the folder {tmp}/missing does not exist"),
    ("{tmp}/fig.txt", "writes .png, .pdf, .svg files, not .txt"),
])
def test_bad_figure_paths_are_refused_before_any_work(capsys, tmp_path, monkeypatch, name, message):
    import ppl_ige.models.common.goal_command as goal_command

    monkeypatch.setattr(goal_command, "timed_plan_and_infer", lambda *a, **k: pytest.fail("planned first"))
    err = one_line_error(capsys, ["reach", "--plot", name.format(tmp=tmp_path)])
    assert message.format(tmp=tmp_path) in err


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root may write anywhere")
def test_an_unwritable_folder_is_refused(capsys, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        assert "is not writable" in one_line_error(capsys, ["reach", "--plot", str(locked / "f.png")])
    finally:
        locked.chmod(0o755)


def test_tables_get_csv_and_refuse_directories(capsys, tmp_path):
    parse = output_file(".csv", (".csv",))
    assert parse(str(tmp_path / "rows")) == str(tmp_path / "rows.csv")
    assert parse(str(tmp_path / "rows.CSV")) == str(tmp_path / "rows.CSV")
    err = one_line_error(capsys, ["batch", "reach", "--observations", str(tmp_path), "--out", str(tmp_path)])
    assert "is a directory" in err
    err = one_line_error(capsys, ["sweep", "grid-game", "--games", "A", "--seeds", "0:1", "--out",
                                  str(tmp_path / "nowhere" / "m.csv")])
    assert "does not exist" in err
