"""Fitting BToM to people (issue 28): predictions fast in beta, the group fits' times, NUTS's
diagnostics, held-out correlations and the model comparison, Experiment 1 (and 2 with --exp2).

    PPL_IGE_DATA=... OPENBLAS_NUM_THREADS=1 python benchmarks/bench_fit_food_trucks.py \
        [--parts beta,svi,nuts,compare] [--repeats 3] [--out benchmarks/results_fit_food_trucks.md]

Parts: ``beta``: one inference (the forward filter over the 78 scenarios at beta 2.5) against
the batched exact predictor at the authors' 20 betas (its beta-independent preparation
included), CPU seconds, ``repeats`` times; ``svi``: the table and SVI group fit of the 16
subjects x 73 analysed scenarios, ``repeats`` seeds; ``nuts``: NUTS (``--chains``, at once in
``--processes`` workers) on the same (``--seed``, ``--centred``, ``--warmup``, ``--samples``,
``--target-accept``, ``--full-mass``);
``compare``: ``fit_food_trucks`` by SVI: PSIS-LOO of every model, 4-fold CV over subjects and
over scenarios. Held-out figures are on folds disjoint from the fits; nothing was tuned on them
(the priors and SVI steps were set before any held-out number was computed; the table's lower
end was moved from beta 0.1 to 0.001, and the model changed to standardized predictions with each
subject's beta summed over the table's nodes, after NUTS diagnostics on the full Experiment 1
data, not after a held-out figure).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

import ppl_ige as ige
from ppl_ige.models.btom.data import load_exp1, load_exp2, load_motion_heuristic, load_people
from ppl_ige.models.btom.fit.hierarchical import derived
from ppl_ige.models.btom.fit.inference_fits import NUTS_CENTRED, NUTS_CHAINS, fit_nuts, fit_svi
from ppl_ige.models.btom.fit.ratings import Ratings
from ppl_ige.models.btom.fit.run import build_tables, fit_food_trucks, known_scenarios
from ppl_ige.models.btom.fit.trucks_predictions import TruckPredictor
from ppl_ige.models.btom.trucks.model import FoodTruckScene, forward_filter, plan_food_trucks
from ppl_ige.models.btom.trucks.world import stimulus_scenario


def cpu(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - t0


def part_beta(repeats: int) -> dict:
    data = load_exp1()
    scene = FoodTruckScene.from_data(data)
    scenarios = [stimulus_scenario(scene.body, s) for s in data.scenarios]
    store = {}
    with ige.handlers.cache(store=store):
        plan = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
    betas = [0.5 * k for k in range(1, 21)]
    one, many = [], []
    for _ in range(repeats):
        _, c, _ = cpu(lambda: [forward_filter(scene, s, 2.5, plan=plan) for s in scenarios])
        one.append(c)
        _, c, _ = cpu(lambda: TruckPredictor(scene, scenarios, "btom", store=store).predict(betas))
        many.append(c)
    return {"one_inference_cpu_s": one, "batch20_cpu_s": many,
            "ratio_median": statistics.median(many) / statistics.median(one)}


def _exp1_ratings():
    data = load_exp1()
    people = load_people(1)
    ratings = Ratings.from_people(people, known_scenarios(1, data), ("desire", "belief"))
    return data, people, ratings


def part_svi(repeats: int) -> dict:
    data, _, ratings = _exp1_ratings()
    tables, c_table, w_table = cpu(lambda: build_tables(1, data, ratings, ("btom",)))
    runs = []
    for seed in range(repeats):
        fit, c, w = cpu(lambda: fit_svi(ratings, tables["btom"], steps=1500, seed=seed))
        beta = derived(fit.flat())["group_log_beta"].exp()
        runs.append({"cpu_s": c, "wall_s": w, "group_beta": float(beta.mean())})
    return {"table_cpu_s": c_table, "table_wall_s": w_table, "runs": runs}


def worst_sites(idata, k: int = 6) -> list:
    """The k coordinates with the largest R-hat: (site[index], R-hat, bulk ESS)."""
    import arviz as az

    rhat, ess = az.rhat(idata), az.ess(idata)
    rows = []
    for v in rhat.data_vars:
        r, e = rhat[v].values.reshape(-1), ess[v].values.reshape(-1)
        shape = rhat[v].values.shape
        for j in range(r.size):
            index = list(map(int, divmod(j, shape[-1]))) if len(shape) == 2 else ([j] if shape else [])
            rows.append((f"{v}{index}", round(float(r[j]), 4), round(float(e[j]), 1)))
    return sorted(rows, key=lambda row: -row[1])[:k]


def part_nuts(draws_path: str | None = None, samples: int = 500, chains: int = NUTS_CHAINS, seed: int = 0,
              centred=NUTS_CENTRED, warmup: int = 300, target_accept: float = 0.85,
              full_mass: bool = False, processes: int | None = None) -> dict:
    wall0 = time.perf_counter()
    data, _, ratings = _exp1_ratings()
    tables, c_table, _ = cpu(lambda: build_tables(1, data, ratings, ("btom",)))
    svi, c_svi, _ = cpu(lambda: fit_svi(ratings, tables["btom"], steps=1500, seed=seed, centred=centred))
    nuts, c_nuts, w_nuts = cpu(lambda: fit_nuts(ratings, tables["btom"], warmup=warmup, samples=samples,
                                                chains=chains, init=svi, seed=seed, progress=True,
                                                centred=centred, target_accept=target_accept,
                                                full_mass=full_mass, processes=processes))
    wall_total = time.perf_counter() - wall0
    d = derived(nuts.flat())
    if draws_path:
        torch.save(nuts.draws, draws_path)
    chains = d["log_beta"].reshape(nuts.diagnostics["chains"], -1, d["log_beta"].shape[-1])
    return {"table_cpu_s": c_table, "svi_cpu_s": c_svi, "nuts_cpu_s": c_nuts, "nuts_wall_s": w_nuts,
            "nuts_workers_cpu_s": _children_cpu_s(), "wall_total_s": wall_total,
            "diagnostics": nuts.diagnostics, "group_beta": float(d["group_log_beta"].exp().mean()),
            "group_beta_chains": [float(v) for v in
                                  d["group_log_beta"].exp().reshape(len(chains), -1).mean(1)],
            "beta_sd": float(nuts.flat()["beta_sd"].mean()),
            "worst_sites": worst_sites(nuts.idata),
            "subject_log_beta": [round(float(v), 3) for v in d["log_beta"].mean(0)],
            "subject_log_beta_chains": [[round(float(v), 3) for v in c.mean(0)] for c in chains],
            "subject_below_-1.5_chains": [[round(float(v), 3) for v in (c < -1.5).double().mean(0)]
                                          for c in chains]}


def _children_cpu_s() -> float:
    """CPU seconds of this process's finished worker processes (the parallel chains)."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def part_compare(experiment: int) -> dict:
    data = load_exp1() if experiment == 1 else load_exp2()
    people = load_people(experiment)
    heuristic = load_motion_heuristic(experiment, data.directory, data.stimuli)
    result, c, w = cpu(lambda: fit_food_trucks(experiment, people, data, method="svi",
                                               motion_heuristic=heuristic, folds=4, progress=True))
    doc = result.to_json()
    return {"cpu_s": c, "wall_s": w, "held_out": doc["held_out"], "comparison": doc["comparison"],
            "group": doc["group"], "timing_s": doc["timing_s"]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--parts", default="beta,svi,nuts,compare")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--exp2", action="store_true", help="also the comparison of Experiment 2")
    p.add_argument("--json", default="/tmp/bench_fit_food_trucks.json")
    p.add_argument("--draws", default=None, help="save NUTS's draws (torch.save) to this file")
    p.add_argument("--samples", type=int, default=500, help="NUTS samples per chain (after --warmup)")
    p.add_argument("--warmup", type=int, default=300, help="NUTS warm-up steps per chain")
    p.add_argument("--target-accept", type=float, default=0.85, help="NUTS's target acceptance probability")
    p.add_argument("--full-mass", action="store_true", help="NUTS with a dense mass matrix")
    p.add_argument("--centred", choices=("none", "both", "offset", "scale"), default=None,
                   help="the offsets' and scales' form (SVI and NUTS of --parts nuts; default: NUTS's, "
                        "inference_fits.NUTS_CENTRED)")
    p.add_argument("--chains", type=int, default=NUTS_CHAINS, help="NUTS chains")
    p.add_argument("--processes", type=int, default=None,
                   help="NUTS chains at once, one worker each (default: one per chain, at most the CPUs)")
    p.add_argument("--seed", type=int, default=0, help="the seed of NUTS and of the SVI fit it starts from")
    args = p.parse_args()
    torch.set_num_threads(1)
    out = {}
    for part in args.parts.split(","):
        if part == "beta":
            out["beta"] = part_beta(args.repeats)
        elif part == "svi":
            out["svi"] = part_svi(args.repeats)
        elif part == "nuts":
            forms = {None: NUTS_CENTRED, "none": False, "both": True}
            centred = forms.get(args.centred, args.centred)
            out["nuts"] = part_nuts(args.draws, args.samples, args.chains, args.seed, centred, args.warmup,
                                    args.target_accept, args.full_mass, args.processes)
        elif part == "compare":
            out["compare_exp1"] = part_compare(1)
            if args.exp2:
                out["compare_exp2"] = part_compare(2)
        print(json.dumps({part: out.get(part, out.get("compare_exp1"))}, default=str), flush=True)
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=str)


if __name__ == "__main__":
    main()
