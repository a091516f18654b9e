"""The fuzz harness's two hard limits (tests/fuzz/harness.py): work past the CPU limit and a wait
past the wall limit are both stopped as :class:`~tests.fuzz.harness.Runaway`, and a run that only
waits a little on a busy machine is not counted against its CPU-time bound."""

import time

import pytest

from tests.fuzz import harness


def test_unbounded_work_is_stopped_by_the_cpu_limit():
    start = time.process_time()
    with pytest.raises(harness.Runaway, match="CPU time"):
        with harness._bounded(0.3, 60.0):
            while True:
                sum(range(1000))
    assert time.process_time() - start < 5.0


def test_a_hang_without_work_is_stopped_by_the_wall_limit():
    start = time.perf_counter()
    with pytest.raises(harness.Runaway, match="wall time"):
        with harness._bounded(60.0, 0.5):
            time.sleep(30)
    assert time.perf_counter() - start < 5.0


def test_waiting_costs_no_cpu_time_against_the_bound(monkeypatch):
    """A command that waits 0.3 s (a loaded machine's scheduler, say) and works little: the
    contract's bound is on its CPU time, so a bound below the wall time still holds."""
    import ppl_ige.models.cli as cli

    def slow_main(argv):
        time.sleep(0.3)
        print("done")
        return 0

    monkeypatch.setattr(cli, "main", slow_main)
    monkeypatch.setitem(harness.BASE_SECONDS, "grid-game", 0.2)
    result = harness.run(["grid-game", "A"])
    assert result.seconds >= 0.3 and result.cpu_seconds < 0.2, result.describe()
    harness.assert_contract(result, json_output=False)
