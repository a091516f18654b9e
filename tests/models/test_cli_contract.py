"""The maintainers' contract checker for the ``ppl-ige`` commands (JSON shapes, exit codes).

It lives outside the repository (``../shared/tools`` beside it); a clone without it skips."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CHECKER = Path(__file__).resolve().parents[3] / "shared" / "tools" / "check_cli_contract.py"


@pytest.mark.skipif(not CHECKER.exists(), reason="no ../shared/tools/check_cli_contract.py beside the repo")
def test_every_command_keeps_its_contract():
    assert shutil.which("ppl-ige"), "the ppl-ige command is not installed"
    result = subprocess.run([sys.executable, str(CHECKER)], capture_output=True, text=True, timeout=1800)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "skip" not in result.stdout, result.stdout
