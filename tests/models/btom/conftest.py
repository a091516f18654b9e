"""One plan store for the BToM tests: each experiment's model plans once per test session."""

import pytest


@pytest.fixture(scope="session")
def plans() -> dict:
    """A plan cache store (``ige.handlers.cache(store=plans)``) shared by the BToM tests."""
    return {}
