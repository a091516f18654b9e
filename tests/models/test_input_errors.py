"""Reading the user's files never ends in a traceback: nesting, encodings and OS errors are one
line and exit 2 (the last line of defence under every command)."""

import subprocess
import sys

import pytest

ENTRY = "import sys; from ppl_ige.models.cli import main; sys.exit(main())"


def fresh_process(*argv):
    done = subprocess.run([sys.executable, "-c", ENTRY, *argv], capture_output=True, text=True, timeout=300)
    err = done.stderr.strip()
    assert done.returncode == 2 and "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize("command", ["reach", "park"])
def test_deeply_nested_json_is_one_line(tmp_path, command):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    assert "nested too deeply" in fresh_process(command, "--scene", str(path))


def test_a_file_that_is_not_text_is_one_line(tmp_path):
    path = tmp_path / "scene.json"
    path.write_bytes(b"\xff\xfe\x00\x81" * 100)
    err = fresh_process("reach", "--scene", str(path))
    assert "scene.json" in err or "UTF-8" in err


def test_a_folder_where_a_recording_should_be_is_one_line(tmp_path):
    (tmp_path / "obs.csv").mkdir()
    err = fresh_process("reach", "--observations", str(tmp_path / "obs.csv"))
    assert "obs.csv" in err
