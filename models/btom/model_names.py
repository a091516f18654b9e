"""The names of the BToM observer's models as the command line spells them (a leaf module: the
commands' option parsers read these without importing the models themselves)."""

from __future__ import annotations

__all__ = ["MODELS", "MOTION_HEURISTIC", "FIT_MODELS", "EXPERIMENTS"]

MODELS = ("btom", "true-belief", "no-cost")
"""The full model and its two lesions (:mod:`.lesions`), as the command line names them."""

MOTION_HEURISTIC = "motion-heuristic"
"""The authors' motion heuristic (no beta), fitted beside the models by ``fit food-trucks``."""

FIT_MODELS = MODELS + (MOTION_HEURISTIC,)
"""The models that can be fitted: BToM, its lesions, and the motion heuristic."""

EXPERIMENTS = (1, 2)
"""Experiment 1 (the food trucks) and Experiment 2 (the food carts)."""
