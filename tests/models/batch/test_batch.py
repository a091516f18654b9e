"""``ppl-ige batch reach|park``: every recording's row equals the posterior computed another way
(the EKF's fast path), a real 2-worker cluster gives the serial run's file, the plans come
from the run's shared store on every worker, a worker killed mid-run loses nothing, and
``--resume`` finishes what a crash left."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige import goals as G
from ppl_ige.goals.timing import plan_timed, timed_posterior
from ppl_ige.models.batch.recordings import plan_store, scene_description, score_recording
from ppl_ige.models.cli import main
from ppl_ige.models.parking.scene import ParkingScene
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.parallel import Shared, connect, map_items

FRAMES = 40


_TIMED = {}


def timed_goal_posterior(scene, y, fixed=False):
    """P(goal | frames 0..t) of the timed model (the ``reach`` command's), (n, K)."""
    key = json.dumps(scene.to_dict(), sort_keys=True)
    if key not in _TIMED:
        with ige.handlers.cache():
            _TIMED[key] = plan_timed(scene, scene.timing_grid())
    return timed_posterior(scene, y, _TIMED[key], fixed=fixed).goal.numpy()


def _write_recording(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([["" if np.isnan(v) else repr(float(v)) for v in r] for r in rows])


@pytest.fixture(scope="module")
def reach_scene(tmp_path_factory):
    scene = dataclasses.replace(ReachingScene.default(), frames=FRAMES)
    path = tmp_path_factory.mktemp("scene") / "short.json"
    scene.save(path)
    return scene, str(path)


@pytest.fixture(scope="module")
def reaches(reach_scene, tmp_path_factory):
    """Eight noisy reaches (two cut short, one with lost frames) and two bad files; the observed
    frames of each good file."""
    scene, _ = reach_scene
    folder = tmp_path_factory.mktemp("reaches")
    observed = {}
    with ige.handlers.cache():
        plans = G.plan_all_goals(scene)
        for i, goal in enumerate((0, 5, 10, 15, 3, 6, 9, 12)):
            y = G.synthetic_observations(scene, goal, seed=40 + i, plans=plans)
            y = y[: FRAMES - 12] if i in (1, 4) else y.copy()
            if i == 2:
                y[7:11] = np.nan
            path = folder / f"reach_{i}.csv"
            _write_recording(path, ("x", "y", "z"), y)
            observed[str(path)] = y
    (folder / "wrong_header.csv").write_text("a,b,c\n0,0,0\n")
    (folder / "millimetres.csv").write_text("x,y,z\n" + "\n".join("300,200,900" for _ in range(5)) + "\n")
    return folder, observed


def _read(path):
    with open(path, newline="") as f:
        return sorted(csv.DictReader(f), key=lambda r: (r["file"], int(r.get("frame") or 0),
                                                        int(r.get("goal") or 0)))


def _reach_args(reaches, reach_scene, method, particles, seed):
    """The arguments of ``batch reach`` over the module's good recordings by a sampling method."""
    return ["reach", "--observations", str(reaches[0] / "reach_*.csv"), "--scene", reach_scene[1],
            "--method", method, "--particles", str(particles), "--seed", str(seed)]


def _serial(capsys, args, tmp_path):
    """Run ``args`` in this process into ``serial.csv``; its rows."""
    status, _ = _batch(capsys, *args, "--out", str(tmp_path / "serial.csv"), "--workers", "0")
    assert status == 0
    return _read(tmp_path / "serial.csv")


def _batch(capsys, *argv):
    status = main(["batch", *argv, "--json"])
    out = capsys.readouterr()
    assert out.out, out.err
    return status, json.loads(out.out)


def test_every_row_is_the_recordings_posterior_by_the_fast_path(capsys, reach_scene, reaches, tmp_path):
    scene, scene_file = reach_scene
    folder, observed = reaches
    out, long = tmp_path / "out.csv", tmp_path / "frames.csv"
    status, summary = _batch(capsys, "reach", "--observations", str(folder), "--scene", scene_file,
                             "--out", str(out), "--per-frame", str(long), "--workers", "0")
    assert status == 0                           # two files failed: rows with their error; the others ran
    assert (summary["items"], summary["ok"], summary["errors"]) == (10, 8, 2)
    rows = {r["file"]: r for r in _read(out)}
    assert "the header must be x,y,z" in rows[str(folder / "wrong_header.csv")]["error"]
    assert "millimetres" in rows[str(folder / "millimetres.csv")]["error"]
    frames = {}
    for r in _read(long):
        frames.setdefault(r["file"], []).append(float(r["p"]))
    with ige.handlers.cache():
        for path, y in observed.items():
            expected = timed_goal_posterior(scene, y)                 # (n, 16): the timed model's fast path
            row = rows[path]
            final = np.array([float(row[f"p_goal_{k}"]) for k in range(16)])
            np.testing.assert_allclose(final, expected[-1], atol=1e-9)
            assert int(row["map_goal"]) == expected[-1].argmax()
            assert float(row["p_map_goal"]) == pytest.approx(expected[-1].max(), abs=1e-9)
            assert int(row["settling_frame"]) == G.settling_frame(expected, expected[-1].argmax())
            seen = int(np.isfinite(y).all(-1).sum())
            assert (int(row["frames"]), int(row["frames_seen"])) == (len(y), seen)
            assert row["error"] == ""
            np.testing.assert_allclose(np.reshape(frames[path], expected.shape), expected, atol=1e-9)
    assert str(folder / "wrong_header.csv") not in frames


def test_the_plans_are_computed_once_and_read_from_the_shared_store_on_every_worker(reach_scene, reaches):
    scene, _ = reach_scene
    folder, observed = reaches
    description = scene_description("reach", scene)
    plans = Shared(plan_store, description, "free")
    files = sorted(observed)
    with connect(workers=2) as client:
        results = map_items(score_recording, [(description, f, plans) for f in files], keys=files,
                            client=client, kwargs={"timing": "free"})
        workers = client.run(os.getpid)
    assert len(workers) == 2 and all(r.ok for r in results)
    built = [r.value["cache"]["timed_tables"]["built"] for r in results]
    assert set(built) <= {0, 1} and 1 <= sum(built) <= len(workers)   # tables once per worker, not per item


def test_a_cluster_writes_the_serial_runs_file_and_the_environment_names_the_scheduler(
        capsys, reach_scene, reaches, tmp_path, monkeypatch):
    args = _reach_args(reaches, reach_scene, "importance", 400, 3)
    serial = _serial(capsys, args, tmp_path)
    status, summary = _batch(capsys, *args, "--out", str(tmp_path / "local.csv"), "--workers", "2")
    assert status == 0 and summary["workers"] == 2
    assert summary["scheduler"].startswith("tcp://127.0.0.1:")
    assert _read(tmp_path / "local.csv") == serial
    with connect(workers=2) as client:
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", client.scheduler.address)
        status, summary = _batch(capsys, *args, "--out", str(tmp_path / "joined.csv"))
        assert status == 0 and summary["scheduler"] == client.scheduler.address
        assert main(["batch", *args, "--out", str(tmp_path / "x.csv"), "--workers", "2"]) == 2
        assert "own workers" in capsys.readouterr().err
    assert _read(tmp_path / "joined.csv") == serial


def test_a_worker_killed_mid_run_leaves_the_file_complete_and_equal_to_the_serial_run(
        capsys, reach_scene, reaches, tmp_path):
    args = _reach_args(reaches, reach_scene, "smc", 600, 1)
    serial = _serial(capsys, args, tmp_path)
    out = tmp_path / "killed.csv"
    with connect(workers=2) as client:
        pids = sorted(client.run(os.getpid).values())
        killed = []

        def kill_after_the_first_row():
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                rows = len(out.read_text().splitlines()) - 1 if out.exists() else 0
                if rows >= 1:
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append((pids[0], rows))
                    return
                time.sleep(0.01)

        watcher = threading.Thread(target=kill_after_the_first_row)
        watcher.start()
        status, summary = _batch(capsys, *args, "--out", str(out), "--scheduler", client.scheduler.address)
        watcher.join()
        assert killed and pids[0] not in client.run(os.getpid).values()
    assert killed[0][1] < 8                                  # killed with recordings still to score
    assert status == 0 and summary["ok"] == 8
    assert _read(out) == serial


def test_resume_runs_only_what_a_crash_left_undone(capsys, reach_scene, reaches, tmp_path):
    _, scene_file = reach_scene
    folder, observed = reaches
    base = ["reach", "--scene", scene_file, "--workers", "0"]
    whole = tmp_path / "whole.csv"
    _batch(capsys, *base, "--observations", str(folder / "reach_*.csv"), "--out", str(whole),
           "--per-frame", str(tmp_path / "whole_frames.csv"))
    out, long = tmp_path / "out.csv", tmp_path / "frames.csv"
    status, summary = _batch(capsys, *base, "--observations", str(folder / "reach_[0-3].csv"),
                             "--out", str(out), "--per-frame", str(long))
    assert status == 0 and summary["ran"] == 4
    text = out.read_text()
    out.write_text(text[: text.rstrip().rfind("\n") + 30])     # a crash tore the last row
    status, summary = _batch(capsys, *base, "--observations", str(folder / "reach_*.csv"),
                             "--out", str(out), "--per-frame", str(long), "--resume")
    assert status == 0 and (summary["skipped"], summary["ran"]) == (3, 5)
    assert _read(out) == _read(whole)
    assert _read(long) == _read(tmp_path / "whole_frames.csv")   # the torn item's frames are not doubled

    assert main(["batch", *base, "--observations", str(folder), "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["batch", *base, "--observations", str(folder), "--out", str(out), "--resume",
                 "--method", "smc"]) == 2
    assert "other options (method" in capsys.readouterr().err


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    scene = ParkingScene.default()
    folder = tmp_path_factory.mktemp("drives")
    observed = {}
    with ige.handlers.cache():
        plans = G.plan_all_goals(scene)
        for spot in (0, 4):
            y = G.synthetic_observations(scene, spot, seed=spot, plans=plans)[:50]
            path = folder / f"drive_{spot}.csv"
            _write_recording(path, [f"{s}_{a}" for s in ("centre", "front") for a in "xyz"], y)
            observed[str(path)] = y
    return scene, folder, observed


def test_batch_park_scores_drives_of_the_cars_two_tracked_points(capsys, drives, tmp_path):
    scene, folder, observed = drives
    status, summary = _batch(capsys, "park", "--observations", str(folder), "--out", str(tmp_path / "o.csv"),
                             "--workers", "0")
    assert status == 0 and summary["ok"] == 2
    rows = {r["file"]: r for r in _read(tmp_path / "o.csv")}
    with ige.handlers.cache():
        for path, y in observed.items():
            expected = timed_goal_posterior(scene, y)[-1]
            got = np.array([float(rows[path][f"p_goal_{k}"]) for k in range(scene.n_spots)])
            np.testing.assert_allclose(got, expected, atol=1e-9)
    reach_header = tmp_path / "reach_like.csv"
    _write_recording(reach_header, ("x", "y", "z"), np.zeros((3, 3)))
    status = main(["batch", "park", "--observations", str(reach_header), "--out", str(tmp_path / "p.csv"),
                   "--workers", "0", "--json"])
    out = capsys.readouterr()
    assert status == 2 and out.out == "" and out.err.count("\n") == 1          # nothing was scored: one line
    assert out.err.startswith("error: all 1 items failed") and "centre_x,centre_y,centre_z,front_x" in out.err


@pytest.mark.parametrize("argv, message", [
    (["--observations", "/nonexistent/*.csv"], "no file matches"),
    (["--observations", "{folder}", "--per-frame", "{out}"], "different files"),
    (["--observations", "{folder}", "--workers", "0", "--scheduler", "tcp://127.0.0.1:9"], "excludes"),
    (["--observations", "{folder}", "--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
    (["--observations", "{folder}", "--particles", "5"], "at least 20"),
    (["--observations", "{folder}", "--scene", "/nonexistent.json"], "does not exist"),
    (["--observations", "{folder}", "--workers", "-1"], "integer >= 0"),
    (["--observations", "{folder}"], "required: --out"),
])
def test_bad_input_exits_2_with_one_line(capsys, reaches, tmp_path, monkeypatch, argv, message):
    import ppl_ige.parallel.cluster as cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1.0)
    folder, _ = reaches
    out = str(tmp_path / "out.csv")
    argv = [a.format(folder=folder, out=out) for a in argv]
    extra = [] if "required" in message else ["--out", out]
    assert main(["batch", "reach", *argv, *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def _readme_dask_config() -> str:
    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    section = readme.split("## Beyond one machine", 1)[1]
    return section.split("```yaml\n", 1)[1].split("```", 1)[0]


def test_a_cluster_started_by_hand_with_the_readmes_config(capsys, reach_scene, reaches, tmp_path):
    import socket
    import subprocess
    import sys

    _, scene_file = reach_scene
    folder, _ = reaches
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "ppl_ige.yaml").write_text(_readme_dask_config())
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**os.environ, "DASK_CONFIG": str(tmp_path / "config")}
    dask = str(Path(sys.executable).parent / "dask")
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    started = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                 "--no-dashboard"], **quiet)]
    try:
        started.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "2",
                                         "--host", "127.0.0.1", "--no-dashboard"], **quiet))
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            settings = client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                           __import__("dask").config.get("distributed.worker.profile.enabled"),
                                           "torch" in __import__("sys").modules))
        assert list(settings.values()) == [(None, False, True)] * 2        # preloaded, glibc's default
        args = ["reach", "--observations", str(folder / "reach_*.csv"), "--scene", scene_file]
        serial = _serial(capsys, args, tmp_path)
        status, summary = _batch(capsys, *args, "--out", str(tmp_path / "cluster.csv"),
                                 "--scheduler", address)
        assert status == 0 and summary["workers"] == 2
        assert _read(tmp_path / "cluster.csv") == serial
    finally:
        for p in started[::-1]:
            p.terminate()
            p.wait(timeout=30)


def test_a_scene_file_naming_your_own_mjcf_model(capsys, tmp_path):
    """``--scene`` with an ``mjcf`` key scores recordings of a user's model (gymnasium's reacher)."""
    import shutil

    from ppl_ige.models.reaching.mjcf_scene import MjcfScene
    from tests.public_models import gymnasium_asset

    shutil.copy(gymnasium_asset("reacher.xml"), tmp_path / "reacher.xml")
    targets = [[0.15, 0.05, 0.01], [0.0, 0.15, 0.01], [-0.1, 0.1, 0.01], [0.12, -0.08, 0.01]]
    (tmp_path / "scene.json").write_text(json.dumps({"mjcf": "reacher.xml", "site": "fingertip",
                                                     "targets": targets, "start": {"joint1": 0.5},
                                                     "horizon": 60}))
    scene = MjcfScene.load(tmp_path / "scene.json")
    (tmp_path / "rec").mkdir()
    observed = {}
    for goal in (1, 3):
        y = G.synthetic_observations(scene, goal, seed=goal)[:40]
        path = tmp_path / "rec" / f"reach_{goal}.csv"
        _write_recording(path, ("x", "y", "z"), y)
        observed[str(path)] = y
    status, summary = _batch(capsys, "reach", "--observations", str(tmp_path / "rec"),
                             "--scene", str(tmp_path / "scene.json"), "--out", str(tmp_path / "o.csv"),
                             "--workers", "0")
    assert status == 0 and summary["ok"] == 2
    rows = {r["file"]: r for r in _read(tmp_path / "o.csv")}
    from ppl_ige.goals.timing import plan_timed, timed_posterior

    with ige.handlers.cache():        # the timed model, as `reach --scene` reads a user's model
        timed = plan_timed(scene, scene.timing_grid())
        for path, y in observed.items():
            expected = timed_posterior(scene, y, timed).goal.numpy()[-1]
            got = np.array([float(rows[path][f"p_goal_{k}"]) for k in range(4)])
            np.testing.assert_allclose(got, expected, atol=1e-9)


def test_the_fixed_timing_lesion_and_recordings_longer_than_the_scene(capsys, reach_scene, tmp_path):
    from ppl_ige.models.reaching.minimum_jerk import minimum_jerk_reach

    scene, scene_file = reach_scene
    folder = tmp_path / "long"
    folder.mkdir()
    observed = {}
    for goal, duration in ((2, 0.4), (13, 1.2)):
        y, _ = minimum_jerk_reach(scene.hand_start(), scene.targets[goal], duration, 0.2, 0.5, scene.body.dt,
                                  0.008, seed=goal)
        assert len(y) > scene.frames
        path = folder / f"mj_{goal}.csv"
        _write_recording(path, ("x", "y", "z"), y)
        observed[str(path)] = y
    for timing in ("free", "fixed"):
        out = tmp_path / f"{timing}.csv"
        status, summary = _batch(capsys, "reach", "--observations", str(folder), "--scene", scene_file,
                                 "--out", str(out), "--workers", "0", "--timing", timing)
        assert status == 0 and summary["ok"] == 2
        rows = {r["file"]: r for r in _read(out)}
        for path, y in observed.items():
            expected = timed_goal_posterior(scene, y, fixed=timing == "fixed")[-1]
            got = np.array([float(rows[path][f"p_goal_{k}"]) for k in range(16)])
            np.testing.assert_allclose(got, expected, atol=1e-9)
            assert int(rows[path]["frames"]) == len(y)
