"""A lab's CSV with a subset of an experiment's scenarios: the fit takes it and says which
scenarios it used; ``--compare-people`` (the paper's measure, over the whole design) refuses
it at once, in one line that points to the fit (issue 28 and issue 30 both hold)."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys

import pytest

from ppl_ige.models.btom.data import load_people

SUBSET = (4, 6, 9)


def _subset_csv(path, subjects=4, scenarios=SUBSET):
    """Experiment 2's release ratings of ``subjects`` subjects in ``scenarios`` only."""
    people = load_people(2)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["experiment", "scenario", "quantity", "option", "subject", "rating"])
        for j, s in enumerate(people.scenarios):
            if s in scenarios:
                for i in range(subjects):
                    for k in range(6):
                        w.writerow([2, s, "world", k + 1, people.subjects[i],
                                    int(people.ratings["world"][i, j, k])])
    return path


def _ppl_ige(*argv):
    exe = shutil.which("ppl-ige")
    command = [exe] if exe else [sys.executable, "-m", "ppl_ige.models.cli"]
    return subprocess.run(command + list(argv), capture_output=True, text=True, timeout=600)


def test_compare_people_refuses_a_subset_and_points_to_the_fit(tmp_path):
    path = _subset_csv(tmp_path / "lab.csv")
    with pytest.raises(ValueError, match=r"no ratings of scenarios 1, 2, 3, 5, 7.*fit food-trucks"):
        load_people(2, path=path)
    done = _ppl_ige("food-trucks", "--experiment", "2", "--compare-people", "--people", str(path))
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "fit food-trucks" in lines[0], done.stderr


def test_the_fit_takes_a_subset_and_says_which_scenarios(tmp_path):
    path, out = _subset_csv(tmp_path / "lab.csv"), tmp_path / "fit.json"
    done = _ppl_ige("fit", "food-trucks", "--experiment", "2", "--people", str(path), "--steps", "30",
                    "--folds", "2", "--draws", "100", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "scenarios used: 4, 6, 9" in done.stdout
    doc = json.loads(out.read_text())
    assert doc["scenarios"] == list(SUBSET) and doc["n_ratings"] == 4 * len(SUBSET) * 6
