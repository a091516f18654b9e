"""Learned local models (Kumar, Todorov & Levine 2016)."""

from .learner import *  # noqa: F401,F403
from .learner import LearnedLocalModels, LocalModelsPlan  # noqa: F401
