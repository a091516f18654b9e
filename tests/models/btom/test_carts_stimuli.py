"""Experiment 2's stimuli built in code (:mod:`ppl_ige.models.btom.data.cart_stimuli`) against the
project's ``exp2_stimuli.json``."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest
import torch

from ppl_ige.models.btom.carts.world import _build_scene
from ppl_ige.models.btom.data.cart_stimuli import exp2_stimuli

# Prose explanations the module words in its own way: compared only as present and textual.
PROSE_KEYS = frozenset({"conventions", "rated_arrangements_note", "note", "rule", "definition", "meaning",
                        "when", "moves", "obs_timing"})
# Entries of the file that the code does not reproduce (checks against the authors' .pomdpx files).
NOT_BUILT = frozenset({"checks"})


@pytest.fixture(scope="module")
def shared_stimuli() -> dict:
    """The project's ``exp2_stimuli.json`` ($PPL_IGE_BTOM_REFERENCE: independent of this code)."""
    data_dir = Path(os.environ.get("PPL_IGE_BTOM_REFERENCE", "/nonexistent"))
    path = data_dir / "exp2_stimuli.json"
    if not path.is_file():
        pytest.skip(f"no {path}")
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def built() -> dict:
    """The stimuli dict built in code, through a JSON round trip as a user's file would be."""
    return json.loads(json.dumps(exp2_stimuli()))


def _is_text(value) -> bool:
    """A string, or a dict of strings (a prose entry)."""
    if isinstance(value, dict):
        return all(isinstance(v, str) for v in value.values())
    return isinstance(value, str)


def _differences(got, want, where: str = "") -> list[str]:
    """Where ``got`` and ``want`` differ (numbers to 1e-12, prose keys only as text)."""
    if isinstance(want, dict):
        if not isinstance(got, dict) or set(got) != set(want):
            return [f"{where}: keys {sorted(got) if isinstance(got, dict) else type(got)} != {sorted(want)}"]
        out = []
        for key in want:
            if key in PROSE_KEYS:
                if not (_is_text(got[key]) and _is_text(want[key])):
                    out.append(f"{where}.{key}: not prose")
                elif isinstance(want[key], dict) and set(got[key]) != set(want[key]):
                    out.append(f"{where}.{key}: keys differ")
            else:
                out.extend(_differences(got[key], want[key], f"{where}.{key}"))
        return out
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{where}: length {len(got) if isinstance(got, list) else type(got)} != {len(want)}"]
        return [d for i, (g, w) in enumerate(zip(got, want)) for d in _differences(g, w, f"{where}[{i}]")]
    if isinstance(want, bool) or isinstance(got, bool) or want is None or isinstance(want, str):
        return [] if got == want and type(got) is type(want) else [f"{where}: {got!r} != {want!r}"]
    if isinstance(want, (int, float)) and isinstance(got, (int, float)):
        close = math.isclose(got, want, rel_tol=0.0, abs_tol=1e-12)
        return [] if close else [f"{where}: {got!r} != {want!r}"]
    return [f"{where}: {got!r} != {want!r}"]


def test_built_stimuli_equal_the_shared_file(built, shared_stimuli):
    want = {k: v for k, v in shared_stimuli.items() if k not in NOT_BUILT}
    assert list(built) == list(want)
    differences = _differences(built, want)
    assert not differences, "\n".join(differences[:20])


def test_scene_from_built_stimuli_equals_scene_from_file(built, shared_stimuli):
    mine, theirs = _build_scene(built), _build_scene(shared_stimuli)
    for name in ("state_ids", "next_state", "percept", "cart_eaten", "terminal", "arrangement", "all_open"):
        assert torch.equal(getattr(mine.world, name), getattr(theirs.world, name)), name
    assert torch.equal(mine.task.priors, theirs.task.priors)
    assert torch.equal(mine.task.rewards, theirs.task.rewards)
    assert (mine.task.cost, mine.task.discount) == (theirs.task.cost, theirs.task.discount)
    assert mine.prior_groups == theirs.prior_groups
    assert mine.scenarios == theirs.scenarios
    assert mine.arrangement_ids == theirs.arrangement_ids
    assert mine.arrangement_labels == theirs.arrangement_labels


def _shared_property(worlds: list[dict], members: list[int]) -> str | None:
    """The property the ``members`` worlds have in common, named like the prior codes ("a3e", "c8", ...)."""
    chosen = [w for w in worlds if w["w"] in members]
    for cart in "ABC":
        for spot in (13, 16, 18):
            at_spot = [w for w in worlds if w["spot_of_cart"][cart] == spot]
            if chosen == at_spot:
                return f"{cart.lower()}{spot % 10}"
            for is_open, flag in ((True, "e"), (False, "f")):
                if cart != "C" and chosen == [w for w in at_spot if w["open"][cart] == is_open]:
                    return f"{cart.lower()}{spot % 10}{flag}"
    return None


def test_priors_and_paths_independently():
    """Priors sum to 1 and boost one property's worlds (4 for specific, 8 for general sets); paths
    follow the grid, with walls blocking and the corridor entered at cell 4."""
    d = exp2_stimuli()
    worlds = d["worlds"]
    assert len(worlds) == 24 and len({w["code"] for w in worlds}) == 24
    test_priors = d["agent_priors"]["priors"]
    assert len(test_priors) == 22
    for p in test_priors:
        assert math.isclose(sum(p["dist"]), 1.0, abs_tol=1e-12)
        if p["code"] == "uniform":
            assert p["boosted_worlds"] == [] and len(set(p["dist"])) == 1
            continue
        assert len(p["boosted_worlds"]) == (4 if len(p["code"]) == 3 else 8)
        assert _shared_property(worlds, p["boosted_worlds"]) == p["code"]
        top = max(p["dist"])
        assert [w for w, v in enumerate(p["dist"], start=1) if v == top] == p["boosted_worlds"]
    assert sorted(p["code"] for p in test_priors[1:]) == sorted(
        [f"{c}{s}{f}" for c in "ab" for s in "368" for f in "ef"] + [f"{c}{s}" for c in "abc" for s in "368"])
    all_open = [w["w"] for w in worlds if all(w["open"].values())]
    for p in d["agent_priors_train"]["priors"]:
        assert math.isclose(sum(p["dist"]), 1.0, abs_tol=1e-12)
        assert {w for w, v in enumerate(p["dist"], start=1) if v > 0} == set(all_open)
    for p in d["true_belief_model_priors"]["priors"]:
        assert math.isclose(sum(p["dist_test"]), 1.0) and sum(p["dist_train"]) == 1.0

    free = {c["idx"] for c in d["grid"]["free_cells"]}
    moves = {1: (-1, 0), 2: (1, 0), 3: (0, -1), 4: (0, 1)}
    for sc in d["scenarios"]:
        assert sc["actions"][0] == 6 and sc["path_states"][:2] == [19, 4]
        x, y = 4, 1
        for a in sc["actions"][1:]:
            nx, ny = x + moves[a][0], y + moves[a][1]
            if nx + 6 * (ny - 1) in free and 1 <= nx <= 6 and 1 <= ny <= 3:
                x, y = nx, ny
        assert sc["path_states"][-1] == x + 6 * (y - 1)
        assert all(s in free for s in sc["path_states"][1:])
        if sc["kind"] == "incomplete":
            assert y == 1 and sc["destination_spot"] is None
        else:
            assert y == 2 and sc["destination_spot"] == x + 12
