"""What an experiment run returns, and the loop both experiments' runners share.

A run plans once under the model's lesion (:func:`.lesions.lesion`) and a plan cache whose
store the caller may pass in, then infers every (beta, scenario); :func:`run_scenarios`
is that loop, timed, and :class:`ExperimentResult` one beta's outcome: the per-scenario
posteriors over the quantities the experiment asks about (Experiment 1: desire and
initial belief; Experiment 2: the 6 rated cart arrangements) and their Pearson
correlation with the authors' reference predictions.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

import ppl_ige as ige

from .lesions import lesion

__all__ = ["ExperimentResult", "check_betas", "run_scenarios", "pearson"]


@dataclass
class ExperimentResult:
    """One model at one beta over a set of scenarios.

    :param experiment: 1 (food trucks) or 2 (food carts).
    :param model: "btom", "true-belief" or "no-cost".
    :param beta: the agent's softmax inverse temperature.
    :param scenarios: per scenario, a JSON-ready dict: ``{"id", "desire": [K, L, M] posterior
        mean levels 1..7, "belief": [L, M, none] posterior mean initial belief, "online":
        {"desire", "belief"} the same after every move}`` (Experiment 1) or ``{"id",
        "arrangements": [P(w1), ..., P(w6)]}``, with ``"online": {"arrangements", "actions"}``
        when asked for (Experiment 2).
    :param correlation: Pearson r with the authors' predictions and the largest absolute
        difference, per quantity (``{"desire", "desire_max_abs_diff", "belief", ..., "n"}`` or
        ``{"arrangements", "arrangements_max_abs_diff", "n"}``, n = scenarios compared); None
        where the reference file has no predictions at ``beta`` or fewer than 2 scenarios compare.
    :param timing_s: wall seconds, ``{"plan", "infer"}`` (the plan time is the run's, shared by
        the betas of one run).
    :param cpu_s: the same in process CPU time (a fairer figure on a shared machine).
    :param posteriors: per scenario, the posterior object itself (a ``FilterResult`` or a
        :class:`ppl_ige.inference.Posterior`), for plots.
    """

    experiment: int
    model: str
    beta: float
    scenarios: list
    correlation: dict | None
    timing_s: dict
    cpu_s: dict
    posteriors: list = field(default_factory=list, repr=False, compare=False)

    def scenario(self, scenario_id: int) -> dict:
        """The entry of one scenario.

        :raises KeyError: if the run did not include it.
        """
        for s in self.scenarios:
            if s["id"] == scenario_id:
                return s
        raise KeyError(f"scenario {scenario_id} is not in this run")

    def to_json(self) -> dict:
        """``{"experiment", "beta", "model", "scenarios", "timing_s"}``, what ``ppl-ige food-trucks
        --json`` prints."""
        return {"experiment": self.experiment, "beta": self.beta, "model": self.model,
                "scenarios": self.scenarios, "timing_s": self.timing_s}


def check_betas(beta) -> tuple[list[float], bool]:
    """One beta or a list of them, as floats.

    :param beta: a number, or a list, tuple or 1-D array of numbers.
    :returns: ``(betas, several)``: the floats, and whether ``beta`` was a list (a runner then
        returns one result per beta rather than one result).
    :raises ValueError: (one line) unless every beta is a finite number > 0.
    """
    several = isinstance(beta, (list, tuple)) or getattr(beta, "ndim", 0) == 1
    out = []
    for b in (beta if several else [beta]):
        try:
            value = float(b)
        except (TypeError, ValueError):
            raise ValueError(f"beta must be a positive number, got {b!r}") from None
        if not math.isfinite(value) or value <= 0:
            raise ValueError(f"beta must be a positive number, got {b!r}")
        out.append(value)
    if not out:
        raise ValueError("beta: give at least one")
    return out, several


def run_scenarios(experiment: int, model: str, betas: list, scenarios: list, plan, infer, correlate,
                  store: dict | None = None, progress: bool = False) -> list[ExperimentResult]:
    """Plan once, then infer every (beta, scenario), under the model's lesion and a plan cache.

    :param experiment: 1 or 2 (which lesions apply).
    :param model: one of :data:`.lesions.MODELS`.
    :param plan: ``plan()`` computes the plan (through ``ige.plan``, so the cache and the
        lesion apply).
    :param infer: ``infer(plan, beta, scenario) -> (row, posterior)``: the JSON-ready row of
        :attr:`ExperimentResult.scenarios` and the posterior object.
    :param correlate: ``correlate(rows, beta) -> dict``, the comparison with the authors'
        predictions; a ``KeyError`` (no predictions at that beta) or n < 2 gives None.
    :param store: the plan cache's store (``ige.handlers.cache(store=...)``); None: a new one.
    :returns: one :class:`ExperimentResult` per beta, scenarios in the order given.
    """
    from tqdm import tqdm

    with ige.handlers.cache(store=store), lesion(model, experiment):
        t0, c0 = time.perf_counter(), time.process_time()
        planned = plan()
        t1, c1 = time.perf_counter(), time.process_time()
        rows = {b: [] for b in betas}
        posteriors = {b: [] for b in betas}
        work = [(b, s) for b in betas for s in scenarios]
        for b, s in tqdm(work, desc=f"experiment {experiment}", disable=not progress, leave=False):
            row, post = infer(planned, b, s)
            rows[b].append(row)
            posteriors[b].append(post)
        t2, c2 = time.perf_counter(), time.process_time()
    timing, cpu = {"plan": t1 - t0, "infer": t2 - t1}, {"plan": c1 - c0, "infer": c2 - c1}
    return [ExperimentResult(experiment=experiment, model=model, beta=b, scenarios=rows[b],
                             correlation=_correlation_if_known(correlate, rows[b], b),
                             timing_s=timing, cpu_s=cpu, posteriors=posteriors[b]) for b in betas]


def _correlation_if_known(correlate, rows: list, beta: float) -> dict | None:
    try:
        out = correlate(rows, beta)
    except KeyError:
        return None
    return out if out["n"] >= 2 else None


def pearson(mine, theirs) -> tuple[float, float]:
    """Pearson r of two equally long sets of numbers, and their largest absolute difference.

    :returns: ``(r, max_abs_diff)``; r is nan where either side is constant.
    """
    mine, theirs = np.ravel(np.asarray(mine, dtype=float)), np.ravel(np.asarray(theirs, dtype=float))
    varies = mine.std() > 0 and theirs.std() > 0
    r = float(np.corrcoef(mine, theirs)[0, 1]) if varies else float("nan")
    return r, float(np.abs(mine - theirs).max())
