"""NUTS's chains at once in forked workers (:mod:`ppl_ige.models.btom.fit.parallel_chains`): the
same draws as one chain after another, the chains in order and really in other processes, and
clear errors for a bad count."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from ppl_ige.models.btom.fit.inference_fits import fit_nuts, fit_svi
from ppl_ige.models.btom.fit.parallel_chains import ChainJob, default_processes, run_chains
from ppl_ige.models.btom.fit.ratings import Ratings
from ppl_ige.models.btom.fit.table import BetaTable
from ppl_ige.threads import torch_threads

from .test_fit import _simulated_people, btom_predictor, exp1  # noqa: F401  (fixtures)


def _toy_chain(chain_seed: int, progress: bool = False):
    gen = torch.Generator().manual_seed(chain_seed)
    draws = {"x": torch.randn(5, generator=gen, dtype=torch.float64),
             "pid": torch.full((5,), os.getpid(), dtype=torch.int64)}
    return draws, torch.arange(5) == chain_seed % 5


def test_chains_in_workers_come_back_in_order_from_other_processes():
    job = ChainJob(_toy_chain, seed=7)
    draws, flags, used = run_chains(job, chains=3, processes=2)
    alone, alone_flags, used_alone = run_chains(job, chains=3, processes=1)
    assert used == 2 and used_alone == 1
    for c in range(3):
        assert torch.equal(draws[c]["x"], alone[c]["x"])               # chain c's seed, in order
        assert torch.equal(flags[c], alone_flags[c])
        assert int(draws[c]["pid"][0]) != os.getpid()                  # sampled in a worker
        assert int(alone[c]["pid"][0]) == os.getpid()
    assert not torch.equal(draws[0]["x"], draws[1]["x"])


@pytest.mark.parametrize("chains, processes", ((0, None), (2, 0), (2, -1)))
def test_a_bad_count_of_chains_or_processes_is_refused(chains, processes):
    with pytest.raises(ValueError, match="at least 1"):
        run_chains(ChainJob(_toy_chain, 0), chains=chains, processes=processes)


def test_default_processes_is_one_per_chain_at_most_the_cpus():
    cpus = len(os.sched_getaffinity(0))
    assert default_processes(1) == 1
    assert default_processes(64) == min(64, cpus)


def test_nuts_in_parallel_draws_what_it_draws_in_turn(btom_predictor):  # noqa: F811
    """Two chains of NUTS (JIT-compiled, NeuTra-preconditioned) on two simulated subjects, in two
    workers and then one after the other here, with one torch thread: the same draws to 1e-12 and
    the same divergences."""
    table = BetaTable(btom_predictor, nodes=9)
    people = _simulated_people(table, [0.5, 3.0], seed=2)
    ratings = Ratings.from_people(people, range(1, 79), ("desire", "belief"))
    with torch_threads(1):
        svi = fit_svi(ratings, table, steps=100, draws=20, seed=0, centred=True)    # NUTS's default form
        runs = {p: fit_nuts(ratings, table, warmup=25, samples=15, chains=2, init=svi, seed=3, processes=p)
                for p in (2, 1)}
    assert runs[2].diagnostics["processes"] == 2 and runs[1].diagnostics["processes"] == 1
    assert runs[2].diagnostics["divergences"] == runs[1].diagnostics["divergences"]
    for site, value in runs[1].draws.items():
        assert value.shape[:2] == (2, 15)
        assert torch.allclose(runs[2].draws[site], value, rtol=0, atol=1e-12), site
    assert not torch.allclose(runs[1].draws["offset_z"][0], runs[1].draws["offset_z"][1])


def test_the_command_samples_nuts_in_its_default_form_with_workers(tmp_path):
    """``fit food-trucks --method nuts`` on a lab's subset of Experiment 2: every model's NUTS fit
    is centred (NUTS's default), its chains ran in 2 workers, and FIT.json records both. With 20
    draws PSIS cannot fit a tail (ArviZ's k is inf): FIT.json says so (null, every unit counted
    over 0.7) and is still written (it was refused as not finite)."""
    import json

    from .test_fit import _cli, _exp2_rows, _write_csv

    path, out = tmp_path / "lab.csv", tmp_path / "fit.json"
    _write_csv(path, _exp2_rows())
    assert _cli(["--experiment", "2", "--people", str(path), "--method", "nuts", "--steps", "30",
                 "--folds", "2", "--warmup", "15", "--samples", "10", "--chains", "2", "--processes", "2",
                 "--draws", "50", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    d = doc["diagnostics"]
    assert (d["chains"], d["processes"], d["samples"], d["centred"]) == (2, 2, 10, True)
    assert doc["settings"]["centred"] is True and doc["settings"]["processes"] == 2
    assert all(np.isfinite(c["elpd"]) for c in doc["comparison"].values())
    assert all(c["pareto_k_max"] is None and c["pareto_k_over_0.7"] == c["n_units"] == 4 * 3
               for c in doc["comparison"].values())
