"""``reach --stream`` and ``park --stream``: one JSON line per frame as frames arrive, equal to
the whole-recording answer; frames from a pipe and from a stub Lab Streaming Layer inlet
(never the network); bad input exits 2 with one line."""

import io
import json
import subprocess
import sys

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige.goals.timing import plan_timed, timed_observations, timed_posterior
from ppl_ige.models.cli import main
from ppl_ige.models.common import stream as S
from ppl_ige.models.common.cli_support import CliError
from ppl_ige.models.parking.scene import ParkingScene
from ppl_ige.models.reaching.scene import ReachingScene

KEYS = ["frame", "posterior", "map", "p_map", "seconds"]
CLI = [sys.executable, "-m", "ppl_ige.models.cli"]


@pytest.fixture(scope="module")
def scene():
    return ReachingScene.default()


@pytest.fixture(scope="module")
def timed(scene):
    with ige.handlers.cache():
        return plan_timed(scene, scene.timing_grid())


def write_csv(path, header, y):
    rows = (",".join("" if np.isnan(v) else f"{v:.6f}" for v in row) for row in y)
    path.write_text(",".join(header) + "\n" + "\n".join(rows) + "\n")
    return path


@pytest.fixture(scope="module")
def reach_file(scene, timed, tmp_path_factory):
    """A 150-frame reach (longer than the scene's 120) with lost frames."""
    y = timed_observations(scene, timed, 9, 3, 30, 150, seed=2)
    y[[12, 13, 70]] = np.nan
    return write_csv(tmp_path_factory.mktemp("stream") / "reach.csv", "xyz", y)


def stream_lines(text):
    lines = [json.loads(line) for line in text.splitlines()]
    for t, line in enumerate(lines):
        assert list(line) == KEYS and line["frame"] == t
        p = np.array(line["posterior"])
        assert line["map"] == int(p.argmax()) and line["p_map"] == p.max() and line["seconds"] >= 0
        assert abs(p.sum() - 1) < 1e-9
    return lines


def run_piped(argv, path):
    with open(path) as stdin:
        return subprocess.run([*CLI, *argv], stdin=stdin, capture_output=True, text=True, timeout=600)


def ready_then(err):
    """stderr's lines after the ready line."""
    lines = err.strip().splitlines()
    assert lines[0].startswith("ready: ") and lines[0].endswith("; reading frames"), err
    return lines[1:]


def test_streamed_lines_equal_the_recordings_posterior(capsys, reach_file):
    done = run_piped(["reach", "--stream"], reach_file)
    assert done.returncode == 0, done.stderr
    assert ready_then(done.stderr) == []
    assert "16 targets x 6 durations x 31 onsets" in done.stderr
    lines = stream_lines(done.stdout)
    assert main(["reach", "--observations", str(reach_file), "--json"]) == 0
    whole = json.loads(capsys.readouterr().out)
    assert len(lines) == whole["observed_frames"] == 150
    np.testing.assert_allclose([line["posterior"] for line in lines], whole["posterior"], rtol=0, atol=1e-8)


def test_park_streams_a_drive(tmp_path):
    scene = ParkingScene.default()
    with ige.handlers.cache():
        timed = plan_timed(scene, scene.timing_grid())
    y = timed_observations(scene, timed, 2, 1, 0, scene.frames, seed=4)
    y[[5, 30]] = np.nan
    header = ("centre_x", "centre_y", "centre_z", "front_x", "front_y", "front_z")
    path = write_csv(tmp_path / "drive.csv", header, y)
    done = run_piped(["park", "--stream", "-", "--timing", "fixed"], path)
    assert done.returncode == 0, done.stderr
    assert "6 spots (the fixed-timing lesion)" in done.stderr and ready_then(done.stderr) == []
    lines = stream_lines(done.stdout)
    expected = timed_posterior(scene, np.round(y, 6), timed, fixed=True).goal.numpy()
    np.testing.assert_allclose([line["posterior"] for line in lines], expected, rtol=0, atol=1e-9)


@pytest.fixture
def planned(monkeypatch, timed):
    """In-process commands reuse the module's plans instead of planning again."""
    monkeypatch.setattr("ppl_ige.goals.timing.plan_timed", lambda scene, grid: timed)


class StubInlet:
    """What ``LslFrames`` asks of a ``pylsl.StreamInlet``: samples, a timeout now and then, an end."""

    def __init__(self, samples):
        self.samples, self.calls = list(samples), 0

    def pull_sample(self, timeout=None):
        self.calls += 1
        if self.calls % 3 == 0:
            return None, None  # nothing arrived within the timeout
        if not self.samples:
            raise EOFError
        return list(self.samples.pop(0)), float(self.calls)


def test_a_stub_lsl_inlet_streams_like_the_pipe(capsys, monkeypatch, planned, scene, timed):
    monkeypatch.setitem(sys.modules, "pylsl", None)  # any use of pylsl would fail: no network, no discovery
    y = timed_observations(scene, timed, 3, 1, 10, 60, seed=7)
    y[20] = np.nan
    names = []

    def fake_open(name):
        names.append(name)
        return StubInlet(y), ()

    monkeypatch.setattr(S, "open_lsl_inlet", fake_open)
    monkeypatch.setattr(S, "lsl_module", lambda: None)          # the stub stands in for pylsl
    assert main(["reach", "--stream", "lsl:hand", "--timing", "fixed"]) == 0
    out = capsys.readouterr()
    assert names == ["hand"] and ready_then(out.err) == []
    lines = stream_lines(out.out)
    expected = timed_posterior(scene, y, timed, fixed=True).goal.numpy()
    np.testing.assert_allclose([line["posterior"] for line in lines], expected, rtol=0, atol=1e-9)


def test_lsl_without_pylsl_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "pylsl", None)
    with pytest.raises(CliError, match=r"needs pylsl.*pip install"):
        S.open_lsl_inlet("hand")


def test_lsl_without_pylsl_is_refused_before_any_planning(capsys, monkeypatch):
    import ppl_ige.goals.timing as timing

    monkeypatch.setitem(sys.modules, "pylsl", None)

    def no_planning(*args, **kwargs):
        raise AssertionError("planned before checking pylsl")

    monkeypatch.setattr(timing, "plan_timed", no_planning)
    assert main(["reach", "--stream", "lsl:hand", "--timing", "fixed"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs pylsl" in err and "ready" not in err


def test_lsl_samples_of_the_wrong_size():
    frames = S.LslFrames(StubInlet([[0.1, 0.2, 0.3], [0.1, 0.2]]), "xyz", "--stream lsl:hand")
    it = iter(frames)
    np.testing.assert_array_equal(next(it), [0.1, 0.2, 0.3])
    with pytest.raises(CliError, match="sample 2 has 2 channels"):
        next(it)


def test_frames_are_read_one_line_at_a_time():
    """Nothing past a frame's line is read before that frame is answered."""

    class Lines(io.StringIO):
        reads = 0

        def readline(self, *a):
            Lines.reads += 1
            return super().readline(*a)

        def read(self, *a):
            raise AssertionError("read the whole stream")

    frames = iter(S.TextFrames(Lines("x,y,z\n\n0.1,0.2,0.3\n,,\nnan,1,2\n"), "xyz"))
    np.testing.assert_array_equal(next(frames), [0.1, 0.2, 0.3])
    assert Lines.reads == 3  # the header, a blank line, the row
    assert np.isnan(next(frames)).all() and np.isnan(next(frames)[0])
    with pytest.raises(StopIteration):
        next(frames)


def one_error_line(lines):
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in lines[0]
    return lines[0]


@pytest.mark.parametrize("text, message", [
    ("u,v,w\n0.1,0.2,0.3\n", "the header must be x,y,z"),
    ("", "no header"),
])
def test_a_bad_header_exits_2(capsys, monkeypatch, planned, text, message):
    monkeypatch.setattr(sys, "stdin", io.StringIO(text))
    assert main(["reach", "--stream"]) == 2
    out = capsys.readouterr()
    assert message in one_error_line(ready_then(out.err)) and out.out == ""


@pytest.mark.parametrize("row, message", [
    ("0.1,0.2", "line 4 has 2 cells"),
    ("0.1,abc,0.3", "'abc' is not a number"),
    ("0.1,inf,0.3", "is not finite"),
    ("300,0.2,0.3", "from the hand's start"),
])
def test_a_bad_row_mid_stream_exits_2_after_the_frames_before_it(capsys, monkeypatch, planned, scene, row,
                                                                   message):
    x, y, z = scene.hand_start()
    good = f"{x:.4f},{y:.4f},{z:.4f}\n"
    monkeypatch.setattr(sys, "stdin", io.StringIO("x,y,z\n" + good * 2 + row + "\n" + good))
    assert main(["reach", "--stream"]) == 2
    out = capsys.readouterr()
    assert message in one_error_line(ready_then(out.err))
    assert [line["frame"] for line in stream_lines(out.out)] == [0, 1]


@pytest.mark.parametrize("argv, message", [
    (["reach", "--stream", "--json"], "excludes --json"),
    (["reach", "--stream", "--observations", "f.csv"], "excludes --observations"),
    (["reach", "--stream", "--target", "1,2"], "excludes --target"),
    (["reach", "--stream", "--duration", "0.5", "--onset", "0.1"], "excludes --duration, --onset"),
    (["reach", "--stream", "--plot", "f.png"], "excludes --plot"),
    (["reach", "--stream", "--method", "smc"], "--method smc is not available"),
    (["reach", "--stream", "--timing", "continuous"], "--timing continuous is not available"),
    (["reach", "--stream", "tcp:hand"], "must be - (standard input) or lsl:NAME"),
    (["reach", "--stream", "--goals", "continuous"], "enumeration cannot list: use --method smc"),
    (["reach", "--goals", "continuous", "--method", "smc"], "--goals continuous is for --stream"),
    (["reach", "--stream", "--goals", "continuous", "--method", "smc", "--particles", "5"], "at least 20"),
    (["park", "--stream", "--spot", "1"], "excludes --spot"),
    (["park", "--stream", "--method", "importance"], "--method importance is not available"),
    (["park", "--stream", "--timing", "continuous"], "--timing continuous is not available"),
])
def test_conflicting_options_exit_2(capsys, argv, message):
    assert main(argv) == 2
    out = capsys.readouterr()
    assert message in one_error_line(out.err.strip().splitlines()) and out.out == ""


def test_conflicting_options_exit_2_through_the_pipe(tmp_path):
    path = tmp_path / "empty.csv"
    path.write_text("x,y,z\n")
    done = run_piped(["reach", "--stream", "--json"], path)
    assert done.returncode == 2 and done.stdout == ""
    assert "excludes --json" in one_error_line(done.stderr.strip().splitlines())


def test_continuous_goals_stream_the_particle_filter(scene, tmp_path, monkeypatch):
    """``--goals continuous``: each line is the online SMC's summary after that frame, the same
    numbers as the library's filter on the same frames and seed."""
    from ppl_ige.goals.atlas_filter import AtlasTables, ContinuousGoalSMC
    from ppl_ige.models.reaching.continuous import PlanBank, scene_atlas, synthetic_reach_to

    monkeypatch.setenv("PPL_IGE_CACHE_DIR", str(tmp_path))
    point = np.array([0.3, -0.05])
    y = synthetic_reach_to(scene, point, seed=1, bank=PlanBank(scene.body))[:70]
    y[10] = np.nan
    text = "x,y,z\n" + "\n".join(",".join("" if np.isnan(v) else repr(float(v)) for v in r) for r in y) + "\n"
    monkeypatch.setattr("sys.stdin", io.StringIO(text))
    out, err = io.StringIO(), io.StringIO()
    monkeypatch.setattr("sys.stdout", out)
    monkeypatch.setattr("sys.stderr", err)
    assert main(["reach", "--stream", "--goals", "continuous", "--method", "smc", "--particles", "300",
                 "--seed", "3"]) == 0
    assert err.getvalue().startswith("ready: a target anywhere on the table, 300 particles")
    lines = [json.loads(line) for line in out.getvalue().splitlines()]
    assert [line["frame"] for line in lines] == list(range(70))
    smc = ContinuousGoalSMC(AtlasTables(scene_atlas(scene), scene.sensor, scene.motion_noise, scene.frames),
                            particles=300, seed=3)
    expected = smc.run(np.round(y, 17))
    for line, e in zip(lines, expected):
        np.testing.assert_allclose(line["posterior"]["mean"], e["mean"], atol=1e-12)
        np.testing.assert_allclose(line["posterior"]["covariance"], e["covariance"], atol=1e-12)
        assert line["map"] == line["posterior"]["mean"] and line["p_map"] is None
    assert len(list(tmp_path.glob("atlas/atlas-*.npz"))) == 1             # built once, kept in the cache
