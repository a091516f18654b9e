"""The command line's start-up (issue 26: one recording's ``reach`` within 5 s, start-up included):
building the whole ``ppl-ige`` parser, every command's options registered, imports none of the
numerical libraries. ``fit food-trucks`` once imported the BToM fit (torch, Pyro, the observer
models: 2.7 s) only to list its model names; they now live in the leaf ``btom.model_names``.
"""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("torch", "pyro", "mujoco", "scipy", "numpy", "matplotlib", "jsonschema")


def test_building_the_parser_imports_no_numerical_library():
    code = (
        "import json, sys\n"
        "from ppl_ige.models.cli import build_parser\n"
        "build_parser()\n"
        f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


def test_the_fit_command_lists_the_models_the_fit_knows():
    from ppl_ige.models.btom.fit.run import FIT_MODELS as fitted
    from ppl_ige.models.btom.lesions import MODELS
    from ppl_ige.models.btom.model_names import FIT_MODELS

    assert fitted is FIT_MODELS and FIT_MODELS[: len(MODELS)] == MODELS
