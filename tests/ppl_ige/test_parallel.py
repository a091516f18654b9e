"""ppl_ige.parallel: items over a real 2-worker LocalCluster give the serial run's results,
in input order, with shared values computed once, failures reported per item, and a worker
killed mid-run costing nothing."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from ppl_ige.parallel import ItemResult, ResultTable, Shared, connect, item_seed, map_items


def noisy_sum(x, table, *, seed, pause=0.0):
    """A draw that depends on the item's seed, its argument and a shared table."""
    if x < 0:
        raise ValueError(f"negative item {x}")
    time.sleep(pause)
    rng = np.random.default_rng(seed)
    return float(x + table["offset"] + rng.normal())


def counted_table(offset, log_path):
    """The shared table; each computation appends a line to ``log_path``."""
    with open(log_path, "a") as f:
        f.write(f"{os.getpid()}\n")
    return {"offset": offset}


@pytest.fixture(scope="module")
def client():
    with connect(workers=2) as c:
        yield c


def _items(log, xs):
    shared = Shared(counted_table, 10.0, str(log))
    return [(x, shared) for x in xs], [f"item-{x}" for x in xs]


def test_item_seeds_depend_on_the_key_and_the_run_seed_only():
    keys = [f"recording_{i:05d}.csv" for i in range(5000)]
    seeds = [item_seed(3, k) for k in keys]
    assert len(set(seeds)) == len(seeds)                   # 5000 draws from 2**31: a collision has p ~ 0.6%
    assert all(0 <= s < 2**31 for s in seeds)
    assert seeds == [item_seed(3, k) for k in keys]
    assert item_seed(4, keys[0]) != seeds[0]
    # uniform over [0, 2**31): the mean of 5000 draws is 2**30 within 4 standard errors
    assert abs(np.mean(seeds) / 2**31 - 0.5) < 4 * (1 / np.sqrt(12 * 5000))
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="seed"):
            item_seed(bad, "a")
    with pytest.raises(ValueError, match="key"):
        item_seed(0, 7)


def test_serial_results_in_input_order_whatever_the_order_of_items(tmp_path):
    items, keys = _items(tmp_path / "log", range(12))
    forward = map_items(noisy_sum, items, keys=keys, seed=5)
    backward = map_items(noisy_sum, items[::-1], keys=keys[::-1], seed=5)
    assert [r.key for r in forward] == keys
    assert [r.value for r in forward] == [r.value for r in backward[::-1]]
    # each value is the function on the item's own seed
    assert forward[4].value == noisy_sum(4, {"offset": 10.0}, seed=item_seed(5, "item-4"))
    assert len((tmp_path / "log").read_text().split()) == 2        # one shared table per run


def test_cluster_equals_serial_and_computes_the_shared_value_once(client, tmp_path):
    items, keys = _items(tmp_path / "log", [3, -1, 0, 7, 2, 9, 4, 1])
    serial = map_items(noisy_sum, items, keys=keys, seed=1)
    (tmp_path / "log").unlink()
    arrived = []
    par = map_items(noisy_sum, items, keys=keys, seed=1, client=client, on_result=arrived.append)
    assert par == serial
    assert sorted(r.key for r in arrived) == sorted(keys)
    assert par[1] == ItemResult("item--1", item_seed(1, "item--1"), error="ValueError: negative item -1")
    assert all(r.ok for i, r in enumerate(par) if i != 1)
    assert len((tmp_path / "log").read_text().split()) == 1        # once per cluster, not per item or worker


def test_chunks_of_items_give_the_same_results(client, tmp_path):
    items, keys = _items(tmp_path / "log", [5, -2, 8, 1, 0, 6, 3])
    serial = map_items(noisy_sum, items, keys=keys, seed=9)
    assert map_items(noisy_sum, items, keys=keys, seed=9, client=client, chunk=3) == serial
    with pytest.raises(ValueError, match="chunk"):
        map_items(noisy_sum, items, keys=keys, client=client, chunk=0)


def test_a_failing_shared_value_fails_its_items_only(client, tmp_path):
    good = Shared(counted_table, 1.0, str(tmp_path / "log"))
    bad = Shared(counted_table, 1.0, str(tmp_path / "no-such-folder" / "log"))
    items = [(1, good), (2, bad), (3, good)]
    serial = map_items(noisy_sum, items, keys=["a", "b", "c"])
    assert [r.ok for r in serial] == [True, False, True]
    assert serial[1].error.startswith("shared value Shared(counted_table")
    assert "FileNotFoundError" in serial[1].error
    assert map_items(noisy_sum, items, keys=["a", "b", "c"], client=client) == serial


def test_bad_keys_are_refused():
    with pytest.raises(ValueError, match="names two items"):
        map_items(noisy_sum, [(1, {}), (2, {})], keys=["a", "a"])
    with pytest.raises(ValueError, match="2 items but 1 keys"):
        map_items(noisy_sum, [(1, {}), (2, {})], keys=["a"])
    with pytest.raises(ValueError, match="strings"):
        map_items(noisy_sum, [(1, {})], keys=[1])


def test_a_worker_killed_mid_run_has_its_items_rerun_elsewhere(tmp_path):
    items, keys = _items(tmp_path / "log", range(16))
    serial = map_items(noisy_sum, items, keys=keys, seed=2, kwargs={"pause": 0.25})
    with connect(workers=2) as c:
        pids = c.run(os.getpid)
        killed = []

        def kill_one(result):
            if not killed:
                victim = sorted(pids.values())[0]
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        par = map_items(noisy_sum, items, keys=keys, seed=2, client=c, kwargs={"pause": 0.25},
                        on_result=kill_one)
        assert killed
        survivors = set(c.run(os.getpid).values())
    assert killed[0] not in survivors
    assert par == serial
    assert all(r.ok for r in par)


def test_connect_refuses_workers_with_a_scheduler_and_reports_an_unreachable_one(monkeypatch):
    with pytest.raises(ValueError, match="own workers"):
        with connect("tcp://127.0.0.1:1", workers=2):
            pass
    with pytest.raises(ValueError, match="integer >= 1"):
        with connect(workers=0):
            pass
    with pytest.raises(ConnectionError, match="tcp://127.0.0.1:9"):
        with connect("tcp://127.0.0.1:9", timeout=1.0):
            pass


def test_connect_joins_the_scheduler_named_by_the_environment(client, monkeypatch):
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", client.scheduler.address)
    with connect() as joined:
        assert joined.scheduler.address == client.scheduler.address
        assert len(joined.scheduler_info(n_workers=-1)["workers"]) == 2


COLUMNS = ("key", "value", "error")


def test_result_table_resumes_whole_rows_and_checks_the_options(tmp_path):
    path = tmp_path / "out.csv"
    with ResultTable(path, COLUMNS, "key", run={"method": "enumerate"}) as t:
        t.write({"key": "a", "value": 1.5})
        t.write({"key": "b", "value": 2.5, "error": None})
    with open(path, "a") as f:
        f.write("c,3.")                                       # a crash in the middle of a row
    with pytest.raises(ValueError, match="--resume"):
        ResultTable(path, COLUMNS, "key", run={"method": "enumerate"})
    with pytest.raises(ValueError, match="method"):
        ResultTable(path, COLUMNS, "key", run={"method": "smc"}, resume=True)
    with pytest.raises(ValueError, match="another header"):
        ResultTable(path, ("key", "other"), "key", run={"method": "enumerate"}, resume=True)
    with ResultTable(path, COLUMNS, "key", run={"method": "enumerate"}, resume=True) as t:
        assert t.done == {"a", "b"}
        t.write({"key": "c", "value": 3.25})
    assert path.read_text().splitlines() == ["key,value,error", "a,1.5,", "b,2.5,", "c,3.25,"]
    with ResultTable(path, COLUMNS, "key", run={"method": "enumerate"}, resume=True, keep={"b"}) as t:
        assert t.done == {"b"}
    with ResultTable(path, COLUMNS, "key", overwrite=True) as t:
        assert t.done == set()
    assert path.read_text().splitlines() == ["key,value,error"]


def test_a_results_file_is_flushed_row_by_row(tmp_path):
    path = tmp_path / "out.csv"
    seen = []
    with ResultTable(path, COLUMNS, "key") as t:
        for k in "abc":
            t.write({"key": k, "value": 1.0})
            seen.append(len(path.read_text().splitlines()))       # read by another handle while open
    assert seen == [2, 3, 4]


def test_the_embedded_cluster_uses_the_loopback_interface_only(client):
    assert client.scheduler.address.startswith("tcp://127.0.0.1:")
    workers = client.scheduler_info(n_workers=-1)["workers"]
    assert all(w.startswith("tcp://127.0.0.1:") for w in workers)
    assert all(v["nthreads"] == 1 for v in workers.values())
    assert threading.active_count() >= 1
