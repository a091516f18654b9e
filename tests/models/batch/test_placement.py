"""``batch`` with no place named: it measures its first items and runs a small batch in this process,
saying so in one line, or a large one on an embedded cluster; the file is the same either way."""

from __future__ import annotations

import csv
import dataclasses
import json

import pytest

import ppl_ige as ige
from ppl_ige import goals as G
from ppl_ige.models.batch import placement
from ppl_ige.models.batch.placement import WORKER_START_S, cluster_pays_off, idle_workers
from ppl_ige.models.cli import main
from ppl_ige.models.reaching.scene import ReachingScene


def _break_even(item_s, overhead_s, workers, start_s=WORKER_START_S):
    """The number of items left from which ``workers`` workers win: S + O + R t / W < R t solved for R."""
    return (start_s + overhead_s) / (item_s * (1 - 1 / workers))


@pytest.mark.parametrize("item_s, overhead_s, workers", [(0.2, 4.0, 2), (0.15, 2.5, 2), (1.5, 3.0, 2),
                                                         (0.2, 4.0, 8), (0.01, 0.5, 4)])
def test_the_rule_switches_at_the_break_even_number_of_items(item_s, overhead_s, workers):
    r = _break_even(item_s, overhead_s, workers)
    below, above = int(r * 0.9), int(r * 1.1) + 1
    assert not cluster_pays_off(below, item_s, overhead_s, workers)
    assert cluster_pays_off(above, item_s, overhead_s, workers)


def test_one_core_or_nothing_left_never_starts_a_cluster():
    assert not cluster_pays_off(10**6, 1.0, 0.0, 1)
    assert not cluster_pays_off(0, 1.0, 0.0, 8)
    # the development machine's timed reach (plans ~3 s, first item ~1 s, then ~0.2 s): 24 run here
    assert not cluster_pays_off(22, 0.2, 4.0, 2) and cluster_pays_off(200, 0.2, 4.0, 2)


@pytest.mark.parametrize("cores, load, idle", [(2, None, 2), (2, 0.0, 2), (2, 1.0, 2), (2, 1.5, 1),
                                               (2, 2.0, 1), (2, 3.0, 0), (2, 7.4, 0), (8, 3.5, 5),
                                               (8, 0.2, 8), (1, 0.0, 1)])
def test_only_the_cores_other_processes_leave_idle_count_as_workers(cores, load, idle):
    assert idle_workers(cores, load) == idle


@pytest.mark.parametrize("cores, load", [(0, 1.0), (2, -0.5), (2, float("nan")), (2, float("inf"))])
def test_idle_workers_refuses_bad_counts(cores, load):
    with pytest.raises(ValueError, match="idle_workers"):
        idle_workers(cores, load)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    scene = dataclasses.replace(ReachingScene.default(), frames=30)
    root = tmp_path_factory.mktemp("placement")
    scene.save(root / "scene.json")
    with ige.handlers.cache():
        plans = G.plan_all_goals(scene)
        for i, goal in enumerate((1, 6, 11, 14)):
            y = G.synthetic_observations(scene, goal, seed=70 + i, plans=plans)
            with open(root / f"reach_{i}.csv", "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(("x", "y", "z"))
                w.writerows(y.tolist())
    return root


def _run(capsys, folder, out, *extra):
    status = main(["batch", "reach", "--observations", str(folder / "reach_*.csv"), "--scene",
                   str(folder / "scene.json"), "--timing", "fixed", "--out", str(out), "--json", *extra])
    got = capsys.readouterr()
    with open(out, newline="") as f:
        rows = sorted(csv.DictReader(f), key=lambda r: r["file"])
    return status, json.loads(got.out), got.err, rows


def test_a_small_batch_runs_here_and_says_so_in_one_line(capsys, folder, tmp_path, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    status, summary, err, rows = _run(capsys, folder, tmp_path / "auto.csv")
    assert status == 0 and summary["workers"] == 0 and summary["scheduler"] is None and summary["ok"] == 4
    said = [line for line in err.splitlines() if "run in this process" in line]
    assert len(said) == 1 and said[0].startswith("warning: batch reach: 4 recordings run in this process")
    _, _, err0, serial = _run(capsys, folder, tmp_path / "serial.csv", "--workers", "0")
    assert rows == serial and "run in this process" not in err0


def test_when_workers_pay_off_the_rest_goes_to_a_cluster_with_the_same_rows(capsys, folder, tmp_path,
                                                                            monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    monkeypatch.setattr(placement, "_cores", lambda: 2)
    monkeypatch.setattr(placement, "_load", lambda: None)  # idle, whatever else this machine runs
    monkeypatch.setattr(placement, "cluster_pays_off", lambda *a, **k: True)
    status, summary, err, rows = _run(capsys, folder, tmp_path / "cluster.csv")
    assert status == 0 and summary["workers"] == 2 and summary["scheduler"].startswith("tcp://127.0.0.1:")
    assert "run in this process" not in err
    _, _, _, serial = _run(capsys, folder, tmp_path / "serial.csv", "--workers", "0")
    assert rows == serial


def test_a_busy_machine_keeps_the_run_here_and_says_why(capsys, folder, tmp_path, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    monkeypatch.setattr(placement, "_cores", lambda: 2)
    monkeypatch.setattr(placement, "_load", lambda: 6.5)
    monkeypatch.setattr(placement, "cluster_pays_off", lambda rest, t, o, workers, **k: workers >= 2)
    status, summary, err, rows = _run(capsys, folder, tmp_path / "busy.csv")
    said = [line for line in err.splitlines() if "run in this process" in line]
    assert status == 0 and summary["workers"] == 0 and len(said) == 1
    assert "other processes keep its cores busy (load average 6.5 on 2 cores)" in said[0]


def test_a_refused_run_still_answers_with_one_line(capsys, folder, tmp_path, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "wrong_header.csv").write_text("a,b,c\n0,0,0\n")
    status = main(["batch", "reach", "--observations", str(bad), "--scene", str(folder / "scene.json"),
                   "--timing", "fixed", "--out", str(tmp_path / "bad.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("error: all 1 items failed"), err
