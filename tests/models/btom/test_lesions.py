"""The lesion mechanism: one ``lesion(model, experiment)`` for both experiments, a handler over
the same observer program, giving the numbers the lesioned models gave before it was merged
(``ppl-ige food-trucks --json`` output recorded from the per-experiment lesion code)."""

from contextlib import nullcontext

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige.handlers import ReplaceMessenger
from ppl_ige.models.btom.carts import model as carts_model
from ppl_ige.models.btom.carts.experiment import run_experiment2
from ppl_ige.models.btom.data import load_exp1, load_exp2
from ppl_ige.models.btom.lesions import MODELS, lesion
from ppl_ige.models.btom.trucks import model as trucks_model
from ppl_ige.models.btom.trucks.experiment import run_experiment1
from ppl_ige.threads import torch_threads

RECORDED = {
    (1, "true-belief", 3): {"desire": [2.0000000917340843, 1.5000001279641209, 3.999999999999999],
                            "belief": [1.0, 0.0, 0.0]},
    (1, "no-cost", 5): {"desire": [5.595910209939782, 3.3400815374660704, 3.340081521916926],
                        "belief": [0.3310728869749458, 0.331072630060524, 0.33785448296453036]},
    (2, "true-belief", 2): {"arrangements": [4.734066702679645e-05, 4.734066702679645e-05,
                                             0.4999052305828332, 4.742875014003179e-05,
                                             0.4999052305828332, 4.742875014003179e-05]},
    (2, "no-cost", 14): {"arrangements": [0.1643830484188998, 0.1643830484188998, 0.16772905301374982,
                                          0.16772905301374982, 0.1678878985673503, 0.1678878985673503]},
}


@pytest.mark.parametrize("experiment", [1, 2])
def test_each_lesion_replaces_one_primitive(experiment):
    assert isinstance(lesion("btom", experiment), nullcontext)
    tb, nc = lesion("true-belief", experiment), lesion("no-cost", experiment)
    assert isinstance(tb, ReplaceMessenger) and tb.type == "update_belief"
    assert isinstance(nc, ReplaceMessenger) and nc.type == "plan"
    module = trucks_model if experiment == 1 else carts_model
    expected = module.true_belief_update if experiment == 1 else module.true_belief_transition
    assert tb.implementation is expected
    assert nc.implementation is module.no_cost_planner


@pytest.mark.parametrize("model,experiment,message", [
    ("oracle", 1, "unknown model 'oracle'; expected one of btom, true-belief, no-cost"),
    ("btom", 3, "unknown experiment 3"),
])
def test_bad_lesions_are_rejected(model, experiment, message):
    with pytest.raises(ValueError, match=message):
        lesion(model, experiment)


def test_models_are_the_full_model_and_two_lesions():
    assert MODELS == ("btom", "true-belief", "no-cost")


@pytest.mark.parametrize("experiment,model,scenario", list(RECORDED))
def test_lesioned_runs_give_the_recorded_posteriors(plans, experiment, model, scenario):
    runner, load = (run_experiment1, load_exp1) if experiment == 1 else (run_experiment2, load_exp2)
    beta = 2.5 if experiment == 1 else 1.5
    with torch_threads(1):
        result = runner(beta, model, [scenario], data=load(), store=plans)
    (row,) = result.scenarios
    assert row["id"] == scenario and result.model == model and result.experiment == experiment
    for quantity, expected in RECORDED[experiment, model, scenario].items():
        np.testing.assert_allclose(row[quantity], expected, rtol=0, atol=1e-9)


def test_the_lesion_is_the_only_difference(plans):
    """The same observer program under ``lesion`` is the lesioned model: a plan computed under
    NoCost differs from the full model's and is not mixed with it in one store."""
    from ppl_ige.models.btom.trucks.model import FoodTruckScene, plan_food_trucks

    scene = FoodTruckScene.from_data(load_exp1())
    with ige.handlers.cache(store=plans):
        full = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
        with lesion("no-cost", 1):
            free = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
        again = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
    assert again is full and free is not full
    assert not np.allclose(full.q.numpy(), free.q.numpy())
