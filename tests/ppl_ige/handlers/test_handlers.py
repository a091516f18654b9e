"""The engine's handlers (cache, replace, record) under Pyro enumeration."""

import warnings

import pyro
import pyro.distributions as dist
import pytest
import torch
from pyro import poutine

import ppl_ige as ige
from ppl_ige.handlers import fingerprint
from ppl_ige.inference import enumerate_posterior

MEANS = torch.tensor([-1.0, 0.0, 2.0])


class LinePlanner:
    """Plans a straight line from 0 to the goal in ``steps`` steps; counts its calls."""

    def __init__(self, steps=4):
        self.steps = steps
        self.calls = 0

    def cache_key(self):
        return ("line", self.steps)

    def __call__(self, body, task):
        self.calls += 1
        goal = MEANS[task]
        frac = torch.arange(1, self.steps + 1, dtype=goal.dtype) / self.steps
        return goal.unsqueeze(-1) * frac


class PointBody:
    def __init__(self, planner):
        self.default_planner = planner

    def cache_key(self):
        return "point"


def model(body, ys):
    goal = pyro.sample("goal", dist.Categorical(torch.ones(3) / 3))
    path = ige.plan(body, goal)
    for t, y in enumerate(ys):
        pyro.sample(f"y_{t}", dist.Normal(path[..., t], 0.5), obs=y)


YS = torch.tensor([0.4, 1.1, 1.4, 2.1])


def test_plan_runs_without_handlers():
    body = PointBody(LinePlanner())
    assert torch.allclose(ige.plan(body, torch.tensor(2)), torch.tensor([0.5, 1.0, 1.5, 2.0]))


def test_enumeration_under_cache_equals_without_and_plans_once():
    planner = LinePlanner()
    body = PointBody(planner)
    plain = enumerate_posterior(model, body, YS)
    calls_plain = planner.calls
    with ige.handlers.cache() as c:
        first = enumerate_posterior(model, body, YS)
        second = enumerate_posterior(model, body, YS)
    assert torch.allclose(plain.probs("goal"), first.probs("goal"))
    assert torch.allclose(first.step_probs("goal"), second.step_probs("goal"))
    assert c.hits >= 1 and planner.calls == calls_plain + c.misses
    closed = torch.stack([dist.Normal(m * torch.arange(1, 5) / 4, 0.5).log_prob(YS).sum() for m in MEANS])
    assert torch.allclose(plain.probs("goal"), torch.softmax(closed, 0), atol=1e-6)


def test_cache_key_separates_implementations():
    body = PointBody(LinePlanner())
    store = {}
    with ige.handlers.cache(store=store):
        enumerate_posterior(model, body, YS)
        with ige.handlers.replace(type="plan", implementation=lambda b, task: torch.zeros(task.shape + (4,))):
            lesioned = enumerate_posterior(model, body, YS)
    assert len(store) == 2
    assert torch.allclose(lesioned.probs("goal"), torch.ones(3) / 3)


@pytest.mark.parametrize("cache_outside", [True, False])
def test_cache_and_replace_compose_in_either_order(cache_outside):
    planner = LinePlanner()
    body = PointBody(planner)
    zeros = lambda b, task: torch.zeros(task.shape + (4,))
    full = enumerate_posterior(model, body, YS).probs("goal")
    store = {}
    c = ige.handlers.cache(store=store)
    lesion = ige.handlers.replace(type="plan", implementation=zeros)
    outer, inner = (c, lesion) if cache_outside else (lesion, c)
    with ige.handlers.cache(store=store):
        enumerate_posterior(model, body, YS)
    for _ in range(2):
        with outer, inner:
            lesioned = enumerate_posterior(model, body, YS).probs("goal")
        assert torch.allclose(lesioned, torch.ones(3) / 3)
    assert c.misses == 1 and c.hits == 1
    with ige.handlers.cache(store=store):
        assert torch.allclose(enumerate_posterior(model, body, YS).probs("goal"), full)


def test_nested_caches_share_keys_and_plan_once():
    planner = LinePlanner()
    body = PointBody(planner)
    outer_store = {}
    with ige.handlers.cache(store=outer_store) as outer:
        with ige.handlers.cache() as inner:
            enumerate_posterior(model, body, YS)
        enumerate_posterior(model, body, YS)
    assert planner.calls == 1 and inner.misses == 1 and outer.hits == 1
    assert set(outer_store) == set(inner.store)


def test_replace_swaps_the_implementation_under_enumeration():
    body = PointBody(LinePlanner())
    flipped = lambda b, task: -MEANS[task].unsqueeze(-1) * torch.arange(1, 5) / 4
    with ige.handlers.replace(type="plan", implementation=flipped):
        post = enumerate_posterior(model, body, -YS)
    assert torch.allclose(post.probs("goal"), enumerate_posterior(model, body, YS).probs("goal"))


def test_record_keeps_plans_with_the_enumerated_batch_shape():
    body = PointBody(LinePlanner())
    with ige.handlers.record(types=("plan",)) as rec:
        enumerate_posterior(model, body, YS)
    plans = rec.values("plan")
    assert plans and all(p.shape[-1] == 4 for p in plans)
    assert any(p.shape[0] == 3 for p in plans)


def test_replace_rejects_unknown_types_and_non_callables():
    with pytest.raises(ValueError, match="unknown primitive"):
        ige.handlers.replace(type="teleport", implementation=lambda: None)
    with pytest.raises(TypeError, match="callable"):
        ige.handlers.replace(type="plan", implementation=3)
    with pytest.raises(ValueError, match="unknown primitive"):
        ige.handlers.cache(types=("plan", "teleport"))
    with pytest.raises(ValueError, match="unknown primitive"):
        ige.handlers.record(types=("sample",))
    with pytest.raises(TypeError, match="model must be callable"):
        ige.handlers.cache(3)


def test_every_handler_reads_the_one_primitive_table():
    """Each handler accepts every effectful primitive of the table (the EKF's precomputation
    too), and each effectful function's type is a row of it."""
    from ppl_ige.distributions.precompute import ekf_precomputation
    from ppl_ige.primitive_table import AGENT_PRIMITIVES, PRIMITIVE_TYPES

    assert "ekf_precomputation" in PRIMITIVE_TYPES
    for t in PRIMITIVE_TYPES:
        assert ige.handlers.replace(type=t, implementation=lambda *a: None).type == t
        assert ige.handlers.cache(types=(t,)).types == (t,)
    assert ige.handlers.record().types == PRIMITIVE_TYPES
    assert set(AGENT_PRIMITIVES) == set(ige.primitives.__all__) - {"PRIMITIVE_TYPES"}
    with ige.handlers.replace(type="ekf_precomputation", implementation=lambda *a: "replaced"):
        assert ekf_precomputation(*range(7)) == "replaced"
    with ige.handlers.record(types=("plan",)) as rec:
        ige.plan(PointBody(LinePlanner()), torch.tensor(0))
    assert [e["type"] for e in rec.entries] == ["plan"]


def test_handlers_take_the_model_first_and_old_orders_warn():
    body = PointBody(LinePlanner())
    zeros = lambda b, task: torch.zeros(task.shape + (4,))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new forms do not warn
        lesioned = ige.handlers.replace(model, type="plan", implementation=zeros)
        ige.handlers.record(types=("plan",)), ige.handlers.record(model), ige.handlers.cache(types=("plan",))
    expected = enumerate_posterior(lesioned, body, YS)
    assert torch.allclose(expected.probs("goal"), torch.ones(3) / 3)
    for old in (lambda: ige.handlers.replace("plan", zeros, model),
                lambda: ige.handlers.replace("plan", zeros)(model),
                lambda: ige.handlers.replace(type="plan", fn=zeros)(model)):
        with pytest.warns(DeprecationWarning, match=r"replace\(model, type=\.\.\., implementation=\.\.\.\)"):
            wrapped = old()
        assert torch.allclose(enumerate_posterior(wrapped, body, YS).probs("goal"), expected.probs("goal"))
    recorded = ige.handlers.record(model, types=("plan",))
    enumerate_posterior(recorded, body, YS)
    with pytest.warns(DeprecationWarning, match=r"record\(model, types=\.\.\.\)"):
        rec = ige.handlers.record(("plan",))
    with pytest.warns(DeprecationWarning, match="record"):
        ige.handlers.record(("plan",), model)
    assert rec.types == ("plan",)
    assert ige.handlers.cache(model, store={}).__name__ == model.__name__


def test_fingerprint_distinguishes_values_and_rejects_opaque_objects():
    assert fingerprint(torch.tensor([1.0, 2.0])) == fingerprint(torch.tensor([1.0, 2.0]))
    assert fingerprint(torch.tensor([1.0, 2.0])) != fingerprint(torch.tensor([1.0, 2.5]))
    assert fingerprint((1, "a")) != fingerprint((1, "b"))
    with pytest.raises(TypeError, match="cache_key"):
        fingerprint(object())


def test_primitive_messages_pass_through_pyro_traces():
    body = PointBody(LinePlanner())
    tr = poutine.trace(model).get_trace(body, YS)
    assert "goal" in tr.nodes and "y_3" in tr.nodes
