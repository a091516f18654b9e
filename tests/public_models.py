"""Public MJCF models to test against: gymnasium's MuJoCo assets, a test dependency.

Nothing here is committed to the repository: the files are read from the installed
``gymnasium`` wheel (``pip install -e ".[test]"`` installs it), and tests copy what they
change to a temporary folder.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

__all__ = ["gymnasium_asset"]


def gymnasium_asset(name: str) -> Path:
    """:returns: the path of gymnasium's MuJoCo asset ``name`` (e.g. ``"reacher.xml"``); the test
    is skipped, saying why, when gymnasium is not installed."""
    spec = importlib.util.find_spec("gymnasium")
    if spec is None or not spec.submodule_search_locations:
        pytest.skip("gymnasium (a test dependency: pip install -e '.[test]') is not installed")
    path = Path(spec.submodule_search_locations[0]) / "envs" / "mujoco" / "assets" / name
    if not path.is_file():
        raise FileNotFoundError(f"gymnasium has no MuJoCo asset {name!r} (looked in {path.parent})")
    return path
