"""The reaching tests' plans: each test module names its ``scene``; its 16 plans are made once
per module and served from one cache store."""

import pytest

import ppl_ige as ige
from ppl_ige import goals as G


@pytest.fixture(scope="module")
def store(scene):
    """One cache store shared by a module's tests: the 16 plans are made once."""
    store = {}
    with ige.handlers.cache(store=store):
        G.plan_all_goals(scene)
    return store


@pytest.fixture(scope="module")
def plans(scene, store):
    with ige.handlers.cache(store=store):
        return G.plan_all_goals(scene)
