"""Bad input, round two (issue 30), the outputs: a file's content never quoted (in an error or a
results table), writers that refuse symlinks, existing files without ``--overwrite`` and special
files and leave nothing on failure (a full disk names the file), MuJoCo's log out of the current
folder, a zero beta step named, and Ctrl-C: a real ``SIGINT`` to a running ``ppl-ige`` (one
``interrupted:`` line, exit status 130) and a batch interrupted mid-run (its finished rows kept for
``--resume``). The tracebacks, bounds and silently wrong answers are in ``test_fuzz_round_two.py``.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import harness
from tests.fuzz.harness import assert_contract, examples
from tests.fuzz.round_two import fresh, make_files, reach_mjcf, refused


@pytest.fixture(scope="module")
def p(tmp_path_factory):
    """The files of :func:`tests.fuzz.round_two.make_files`."""
    return make_files(tmp_path_factory.mktemp("round_two"))


# --- secrets ------------------------------------------------------------------------------------

SECRET_LINES = st.builds(
    lambda user, uid, home: f"{user}:x:{uid}:{uid}:{user}:/home/{home}:/bin/sh",
    st.text("abcdefghijklmnopqrstuvwxyz", min_size=8, max_size=12), st.integers(100, 60000),
    st.text("abcdefghijklmnopqrstuvwxyz", min_size=8, max_size=12),
) | st.builds(lambda key: f"AWS_SECRET_ACCESS_KEY={key}", st.text("ABCDEFGHJKLMNPQRSTUVWXYZ0123456789",
                                                                 min_size=20, max_size=40))


@given(line=SECRET_LINES, option=st.sampled_from(["--observations", "--targets", "--start"]),
       where=st.sampled_from(["header", "cell"]))
@settings(max_examples=examples(6))
def test_a_files_content_is_never_quoted(p, line, option, where):
    path = fresh(p, "f.csv")
    header = {"--start": "joint1", "--observations": "x,y,z", "--targets": "x,y,z"}[option]
    path.write_text(f"{line}\n1,2,3\n" if where == "header" else f"{header}\n{line}\n")
    argv = (["reach", "--mjcf", p["reacher"], "--site", "fingertip", "--targets", str(path)]
            if option == "--targets" else reach_mjcf(p, option, str(path)))
    said = refused(argv, option)
    assert line[:12] not in said, said


@given(line=SECRET_LINES, where=st.sampled_from(["first line", "subject", "option", "quantity", "rating"]))
@settings(max_examples=examples(5))
def test_a_people_file_is_never_quoted(p, line, where):
    """A people's judgments file whose first line, or one cell of a row under the right header,
    is a secret-looking line: refused, naming the file and what is wrong, never quoting it."""
    rows = Path(p["people"]).read_text().splitlines()
    cells = rows[1].split(",")                  # experiment,scenario,quantity,option,subject,rating
    column = {"subject": 4, "option": 3, "quantity": 2, "rating": 5}.get(where)
    if column is not None:
        cells[column] = line.replace(",", ";")
    text = [line, *rows[1:]] if column is None else [rows[0], ",".join(cells), *rows[2:]]
    people = fresh(p, "people.csv")
    people.write_text("\n".join(text) + "\n")
    argv = ["food-trucks", "--experiment", "2", "--compare-people", "--people", str(people), "--boot", "1",
            "--data", str(harness.BTOM_DATA)]
    said = refused(argv, str(people))
    assert line[:12] not in said and line[-12:] not in said, said


@given(line=SECRET_LINES)
@settings(max_examples=examples(1))
def test_a_batch_table_carries_the_error_kind_not_the_content(p, line):
    folder = fresh(p, "recs")
    folder.mkdir()
    (folder / "secret.csv").write_text(f"{line}\n")
    (folder / "ok.csv").write_text(harness.hand_csv(6))
    out = folder.parent / "table.csv"
    result = harness.run(["batch", "reach", "--observations", str(folder), "--out", str(out),
                          "--workers", "0", "--timing", "fixed"])
    assert_contract(result, json_output=False)
    table = out.read_text()
    assert "header must be x,y,z" in table and line[:12] not in table and line[:12] not in result.err


# --- writers ------------------------------------------------------------------------------------

@given(kind=st.sampled_from(["symlink", "existing"]), suffix=st.sampled_from([".png", ".svg"]))
@settings(max_examples=examples(3))
def test_a_plot_never_follows_a_symlink_nor_overwrites(p, kind, suffix):
    target = fresh(p, "precious.txt")
    target.write_text("keep me")
    plot = target.with_name("fig" + suffix)
    if kind == "symlink":
        plot.symlink_to(target)
    else:
        plot.write_text("an old figure")
    before = plot.read_text()
    refused(["grid-game", "A", "--rounds", "2", "--plot", str(plot)],
            "symbolic link" if kind == "symlink" else "--overwrite")
    assert target.read_text() == "keep me" and plot.read_text() == before
    assert sorted(q.name for q in plot.parent.iterdir()) == sorted({plot.name, target.name})


def test_overwrite_replaces_a_figure_whole_and_leaves_no_temporary_file(p):
    plot = fresh(p, "fig.png")
    plot.write_text("an old figure")
    from ppl_ige.models.cli import main

    assert main(["grid-game", "A", "--rounds", "2", "--plot", str(plot), "--overwrite"]) == 0
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [q.name for q in plot.parent.iterdir()] == ["fig.png"]


@given(special=st.sampled_from(["/dev/full", "/dev/null", "/dev/zero"]),
       option=st.sampled_from(["--plot", "--out"]))
@settings(max_examples=examples(3))
def test_special_files_are_no_outputs(p, special, option):
    argv = (["grid-game", "A", "--rounds", "2", "--plot", special] if option == "--plot" else
            ["sweep", "grid-game", "--games", "A", "--seeds", "0:1", "--out", special])
    refused(argv, special, "device")
    assert not Path(special + (".png" if option == "--plot" else ".csv")).exists()


def test_a_name_too_long_for_the_run_record_is_refused_before_any_work(p):
    out = p["dir"] / ("r" * 250 + ".csv")
    refused(["sweep", "grid-game", "--games", "A", "--seeds", "0:1", "--out", str(out)], "--out", ".run.json")


def test_a_full_disk_names_the_file_and_leaves_nothing(p, monkeypatch):
    """A batch whose first row cannot be written: one line naming --out and the file, and no
    header-only table, run record or temporary file left for the next run to trip on."""
    from ppl_ige.parallel.results_file import ResultTable

    def full(self, rows):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(ResultTable, "write_many", full)
    out = fresh(p, "grid.csv")
    refused(["sweep", "grid-game", "--games", "A", "--seeds", "0:2", "--out", str(out), "--workers", "0"],
            "--out", str(out), "No space left", "free space")
    assert list(out.parent.iterdir()) == []


@pytest.mark.parametrize("failing", [".run.json", ".csv"])
def test_a_batch_start_that_cannot_be_written_leaves_nothing(p, monkeypatch, failing):
    """The run record and the header are each written to a temporary file and renamed: a rename
    that fails (a full disk) leaves no table, no run record and no temporary file, fresh or over
    an old run's files with --overwrite (which then keep no record of other options)."""
    import ppl_ige.validation.output_files as output_files

    real = os.replace

    def full(src, dst):
        if str(dst).endswith(failing):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)

    out = fresh(p, "grid.csv")
    argv = ["sweep", "grid-game", "--games", "A", "--seeds", "0:2", "--out", str(out), "--workers", "0"]
    monkeypatch.setattr(output_files.os, "replace", full)
    refused(argv, str(out), "No space left")
    assert list(out.parent.iterdir()) == []
    monkeypatch.setattr(output_files.os, "replace", real)
    assert harness.run(argv).status == 0
    before = {f.name: f.read_bytes() for f in out.parent.iterdir()}
    monkeypatch.setattr(output_files.os, "replace", full)
    refused([*argv[:-2], "--workers", "0", "--seeds", "0:3", "--overwrite"], "No space left")
    left = {f.name: f.read_bytes() for f in out.parent.iterdir()}
    assert left == (before if failing == ".run.json" else {}), sorted(left)


def test_a_full_disk_under_a_figure_names_it(p, monkeypatch):
    from ppl_ige.models.common import cli_support as cli

    def draw(*args, path, **kwargs):
        Path(path).write_bytes(b"half a figure")
        raise OSError(errno.ENOSPC, "No space left on device")

    plot = fresh(p, "fig.png")
    with pytest.raises(cli.CliError, match=r"--plot: cannot write .*fig\.png \(No space left on device\)"):
        cli.save_figure(draw, str(plot))
    assert list(plot.parent.iterdir()) == []


def test_mujocos_log_goes_to_the_cache_folder_not_the_current_one(tmp_path, monkeypatch):
    import mujoco

    import ppl_ige.physics  # noqa: F401 - installs the handler
    from ppl_ige.physics import mujoco_log

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PPL_IGE_MUJOCO_LOG", str(tmp_path / "cache" / "mujoco.log"))
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint name="j"/><geom size="0.1" mass="1"/></body></worldbody>'
        '<actuator><motor joint="j"/></actuator></mujoco>')
    data = mujoco.MjData(model)
    data.qvel[0] = 1e300                                    # unstable: MuJoCo warns
    mujoco.mj_step(model, data)
    assert mujoco.get_mju_user_warning() is mujoco_log.log_warning
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert "unstable" in (tmp_path / "cache" / "mujoco.log").read_text()


# --- unhelpful ----------------------------------------------------------------------------------

@given(step=st.sampled_from(["0", "-0.5", "0.0", "-2"]))
@settings(max_examples=examples(2))
def test_a_beta_range_with_no_step_says_the_step(p, step):
    refused(["sweep", "food-trucks", "--experiment", "2", "--beta", f"0.5:4:{step}", "--out",
             str(fresh(p, "s.csv")), "--data", str(harness.BTOM_DATA)], "STEP must be", "> 0")


# --- Ctrl-C -------------------------------------------------------------------------------------

def _ppl_ige() -> list:
    exe = Path(sys.executable).with_name("ppl-ige")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "ppl_ige.models.cli"]


def test_ctrl_c_on_a_running_command_is_one_line_and_status_130(tmp_path):
    """``reach --stream -`` plans, says ``ready:``, then waits for frames on stdin; SIGINT there
    (a real signal to a real process) ends it with one ``interrupted:`` line and status 130."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen([*_ppl_ige(), "reach", "--stream", "-"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    try:
        ready = proc.stderr.readline()                      # blocks until the plans are made
        assert ready.startswith("ready:"), ready
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (proc.returncode, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted: ") and "Traceback" not in err, err
    assert not list(tmp_path.iterdir())


START_MARKERS = ("pathlib", "ppl_ige.command_start", "ppl_ige.models.cli",
                 "ppl_ige.models.common.goal_command", "ppl_ige.models.cli_checks")
"""Points of ``ppl-ige``'s start-up, in order: ``pathlib`` (with an editable install, imported by
its path finder while Python's ``site`` module runs the ``.pth`` files, before the ``ppl-ige``
script's first line: the handler there is setup.py's ``00-ppl-ige-ctrl-c.pth``), the package's
first module (the start-up handler in place), the command line's module, a family's command
module while the parser is built, the checks that run just before the command; ``-X importtime``
prints each one's line on stderr the moment its import has finished, so the signal lands there
however loaded the machine is."""


def _interrupted_start(folder: Path, marker: str | None) -> tuple[int, list, list]:
    """Start ``ppl-ige grid-game A --plot fig.png`` in ``folder`` and send SIGINT at once
    (``marker`` None) or as soon as the import of ``marker`` has finished; return the exit status,
    stderr's lines (less ``-X importtime``'s) and the files left in ``folder``."""
    exe = _ppl_ige()
    command = [*exe[:1], *(["-X", "importtime"] if marker else []), *exe[1:]] if exe[0] == sys.executable \
        else ([sys.executable, "-X", "importtime", exe[0]] if marker else exe)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([*command, "grid-game", "A", "--rounds", "3", "--plot", "fig.png"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=folder, env=env)
    seen = []
    try:
        while marker is not None:
            line = proc.stderr.readline()
            seen.append(line)
            if not line or line.split("|")[-1].strip() == marker:
                break
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines = [line for line in "".join(seen + [rest]).splitlines() if not line.startswith("import time:")]
    return proc.returncode, lines, sorted(f.name for f in folder.iterdir())


@pytest.mark.parametrize("marker", [None, *START_MARKERS])
def test_ctrl_c_while_starting_is_one_line_and_status_130(tmp_path, marker):
    """A real SIGINT at each point of start-up: one ``interrupted:`` line and exit 130 (or, when the
    command finished first, exit 0 and its figure); never a traceback; the figure whole or absent,
    nothing else left. Sent at once (``marker`` None) it can land before the interpreter has a
    handler: the process then ends by the signal itself (a shell's status 130), printing nothing."""
    status, lines, left = _interrupted_start(tmp_path, marker)
    text = "\n".join(lines)
    python_own = "Fatal Python error: init_import_site: Failed to import the site module"
    if marker is None and status == 1 and lines[:1] == [python_own]:
        # Python's own report, from its site module before it reaches the first .pth file (the
        # interpreter's start-up, which no project code reaches: setup.py, README "Ctrl-C").
        assert "ppl_ige" not in text and "__editable__" not in text, text
        return
    assert "Traceback" not in text, text
    if status == -signal.SIGINT:
        assert marker is None and lines == [], (marker, text)   # before any handler: nothing printed
    elif status == 130:
        assert len(lines) == 1 and lines[0].startswith("interrupted: Ctrl-C: "), text
    else:
        assert status == 0 and marker == START_MARKERS[-1], (status, text)
    assert left in ([], ["fig.png"]), left
    if left:
        data = (tmp_path / "fig.png").read_bytes()
        assert data.startswith(b"\x89PNG") and data.rstrip(b"\x00").endswith(b"IEND\xaeB`\x82"), len(data)


def test_the_start_up_handler_is_the_first_pth_file_site_runs():
    """setup.py's ``.pth`` file is installed in this environment's site-packages and sorts first
    among that folder's ``.pth`` files (``site`` runs them in sorted order): before an editable
    install's path finder, whose import is most of ``site``'s time."""
    import sysconfig

    folder = Path(sysconfig.get_paths()["purelib"])
    pth = folder / "00-ppl-ige-ctrl-c.pth"
    assert pth.is_file(), f"{pth} missing: reinstall (pip install -e .)"
    assert sorted(f.name for f in folder.glob("*.pth"))[0] == pth.name
    lines = [line for line in pth.read_text().splitlines() if line.startswith("import ")]
    assert len(lines) == 1 and "_signal.signal(_signal.SIGINT" in lines[0] and "os._exit(130)" in lines[0]


def test_ctrl_c_in_a_batch_keeps_the_finished_rows_for_resume(p, monkeypatch):
    """KeyboardInterrupt after the first item of a sweep: exit 130, the finished row kept (whole),
    and ``--resume`` runs only the rest; one before any row leaves nothing."""
    import ppl_ige.parallel as parallel

    real = parallel.map_items

    def interrupted_after(n):
        def fake(work, items, *, on_result=None, keys=(), **kw):
            def counted(result):
                on_result(result)
                if counted.n + 1 >= n:
                    raise KeyboardInterrupt
                counted.n += 1
            counted.n = 0
            if n == 0:
                raise KeyboardInterrupt
            return real(work, items, on_result=counted, keys=keys, **kw)
        return fake

    out = fresh(p, "m.csv")
    argv = ["sweep", "grid-game", "--games", "A", "--seeds", "0:3", "--rounds", "2", "--out", str(out),
            "--workers", "0"]
    from ppl_ige.models.cli import main

    monkeypatch.setattr(parallel, "map_items", interrupted_after(0))
    assert main(argv) == 130 and list(out.parent.iterdir()) == []
    monkeypatch.setattr(parallel, "map_items", interrupted_after(1))
    assert main(argv) == 130
    assert len(out.read_text().strip().splitlines()) == 2 and out.with_name("m.csv.run.json").is_file()
    monkeypatch.setattr(parallel, "map_items", real)
    result = harness.run([*argv, "--resume", "--json"])
    assert_contract(result, json_output=True)
    summary = json.loads(result.out)
    assert (summary["skipped"], summary["ran"]) == (1, 2), summary
