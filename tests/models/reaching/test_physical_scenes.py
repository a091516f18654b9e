"""Physically impossible reaching scenes are refused with their reason, and targets the arm cannot
reach are an error of the command unless ``--allow-unreachable`` (issue 16).

The references are geometry: the table box of ``build_arm`` (top at ``table_height``, 4 cm
thick), the arm's span from the shoulder (upper arm + forearm + palm = 0.68 m), and the built-in
scene, which is possible and within reach.
"""

import dataclasses
import json

import numpy as np
import pytest

from ppl_ige.models.cli import main
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.physics.arm import default_targets


@pytest.fixture(scope="module")
def scene():
    return ReachingScene.default()


def test_the_built_in_scene_is_possible_and_within_reach(scene):
    assert scene.physical_problems() == []
    r = scene.reachability()
    assert r.reachable.all() and r.distance.max() < 0.01


def test_targets_inside_the_table_are_refused(scene):
    sunk = scene.targets.copy()
    sunk[[2, 7], 2] = scene.table_height - 0.01                 # 1 cm under the top, over the table
    with pytest.raises(ValueError, match=r"targets \[2, 7\] lie inside the table \(below its top at 0.75"):
        dataclasses.replace(scene, targets=sunk)
    beside = scene.targets.copy()
    beside[2] = [0.2, 0.8, 0.70]                                # beside the table (y 0.1 +- 0.45): possible
    assert dataclasses.replace(scene, targets=beside).physical_problems() == []


def test_a_start_pose_in_the_table_or_off_the_joints_is_refused(scene):
    with pytest.raises(ValueError, match="the start pose puts the arm 1.6 cm into the table"):
        dataclasses.replace(scene, table_height=0.80, targets=default_targets(0.80))
    sx, sy, sz = scene.arm.shoulder                                   # the person seated as much higher
    higher = dataclasses.replace(scene, table_height=0.80, targets=default_targets(0.80),
                                 arm=dataclasses.replace(scene.arm, shoulder=(sx, sy, sz + 0.05)))
    assert higher.physical_problems() == []
    pose = list(scene.start_pose)
    pose[3] = 3.0                                                     # elbow flexion: its range is 0..2.6
    with pytest.raises(ValueError, match=r"start_pose joints \[3\] lie outside their ranges \[\[0.0, 2.6"):
        dataclasses.replace(scene, start_pose=tuple(pose))


def test_unreachable_targets_are_an_error_unless_allowed(scene, tmp_path, capsys):
    d = scene.to_dict()
    far = np.array(d["targets"])
    far[5] = [1.2, 0.1, 0.78]                                   # 1.2 m ahead: beyond the 0.68 m span
    d["targets"] = far.tolist()
    path = tmp_path / "far.json"
    path.write_text(json.dumps(d))
    assert main(["reach", "--scene", str(path), "--timing", "fixed", "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.count("\n") == 1
    assert "targets [5] are out of reach (up to 0.553 m beyond" in out.err
    assert "--allow-unreachable" in out.err
    assert main(["reach", "--scene", str(path), "--timing", "fixed", "--allow-unreachable", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert [u["goal"] for u in record["unreachable"]] == [5]
    span = np.linalg.norm(far[5] - np.asarray(scene.arm.shoulder)) - scene.arm.reach
    assert record["unreachable"][0]["beyond_m"] == pytest.approx(span, abs=0.002)  # the straight arm's gap
