"""``ppl-ige reach``: the JSON contract, observations from CSV, and bad input (exit 2, one line)."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige import goals as G
from ppl_ige.goals.timing import plan_timed, timed_posterior
from ppl_ige.models import reaching as R
from ppl_ige.models.cli import main

FRAMES = 40


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "short.json"
    dataclasses.replace(R.ReachingScene.default(), frames=FRAMES).save(path)
    return str(path)


def run_json(capsys, *argv):
    status = main(["reach", *argv, "--json"])
    out = capsys.readouterr()
    assert status == 0, out.err
    return json.loads(out.out)


def test_json_contract(capsys, scene_file):
    out = run_json(capsys, "--scene", scene_file, "--target", "1,2", "--seed", "0")
    assert set(out) >= {"targets", "hand_start", "dt", "frames", "true_target", "posterior", "timing_s"}
    scene = R.ReachingScene.load(scene_file)
    np.testing.assert_allclose(out["targets"], scene.targets)
    np.testing.assert_allclose(out["hand_start"], scene.hand_start())
    assert out["true_target"] == 6 and out["frames"] == FRAMES and out["dt"] == pytest.approx(0.01)
    post = np.array(out["posterior"])
    assert post.shape == (FRAMES, 16)
    np.testing.assert_allclose(post.sum(-1), 1.0, atol=1e-9)
    assert post[-1].argmax() == 6
    assert out["timing_s"]["plan"] > 0 and out["timing_s"]["infer"] > 0
    again = run_json(capsys, "--scene", scene_file, "--target", "1,2", "--seed", "0")
    np.testing.assert_allclose(again["posterior"], out["posterior"])


def test_observations_csv_prefix_with_lost_frames(capsys, scene_file, tmp_path):
    scene = R.ReachingScene.load(scene_file)
    y = G.synthetic_observations(scene, 9, seed=1)[:15]
    y[3] = np.nan
    y[7, 1] = np.nan                              # one empty cell loses the frame
    path = tmp_path / "obs.csv"
    lines = ["x,y,z"] + [",".join("" if (np.isnan(v) and t == 3) else f"{v:.6f}" for v in row)
                         for t, row in enumerate(y)]
    path.write_text("\n".join(lines) + "\n")
    out = run_json(capsys, "--scene", scene_file, "--observations", str(path))
    assert out["true_target"] is None
    post = np.array(out["posterior"])
    assert post.shape == (15, 16)
    np.testing.assert_allclose(post[3], post[2], atol=1e-12)            # lost frames change nothing
    np.testing.assert_allclose(post[7], post[6], atol=1e-12)
    with ige.handlers.cache():
        timed = plan_timed(scene, scene.timing_grid())
        expected = timed_posterior(scene, np.round(y, 6), timed).goal.numpy()
    np.testing.assert_allclose(post, expected, atol=1e-8)


def test_summary_and_plot(capsys, scene_file, tmp_path):
    png = tmp_path / "reach.png"
    assert main(["reach", "--scene", scene_file, "--target", "0,0", "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "true target: 0 (row 0, col 0" in text and "leading targets" in text
    assert png.exists() and png.stat().st_size > 10_000


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("argv, message", [
    (["--target", "4,0"], "off the 4x4 grid"),
    (["--target", "1"], "ROW,COL"),
    (["--target", "a,b"], "ROW,COL"),
    (["--observations", "/nonexistent/obs.csv"], "/nonexistent/obs.csv does not exist"),
    (["--scene", "/nonexistent/scene.json"], "does not exist"),
    (["--method", "psychic"], "invalid choice"),
    (["--seed", "x"], "must be an integer >= 0"),
    (["--seed", "-1"], "must be an integer >= 0"),
    (["--particles", "3"], "at least 20"),
])
def test_bad_arguments(capsys, argv, message):
    assert main(["reach", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("name, text, message", [
    ("cols.csv", "u,v\n1,2\n", "header must be x,y,z"),
    ("empty.csv", "", "empty file"),
    ("lost.csv", "x,y,z\n,,\nnan,nan,nan\n", "no usable frame"),
    ("header_only.csv", "x,y,z\n", "header_only.csv: no rows under the header"),
    ("word.csv", "x,y,z\n0.1,abc,0.2\n", "not a number"),
    ("short.csv", "x,y,z\n0.1,0.2\n", "has 2 cells"),
    ("inf.csv", "x,y,z\n0.1,inf,0.2\n", "not finite"),
    ("long.csv", "x,y,z\n" + "0.1,0.2,0.8\n" * 252,
     "long.csv: more rows than the 251 frames (2.5 s of 0.01 s) a recording may have"),
])
def test_bad_observation_files(capsys, scene_file, tmp_path, name, text, message):
    path = _write(tmp_path, name, text)
    assert main(["reach", "--scene", scene_file, "--observations", path]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_bad_scene_and_conflicting_options(capsys, scene_file, tmp_path):
    bad = _write(tmp_path, "bad.json", json.dumps({"table_height": 0.75}))
    assert main(["reach", "--scene", bad]) == 2
    assert "bad.json: missing key 'targets'" in capsys.readouterr().err
    d = R.ReachingScene.load(scene_file).to_dict()
    d["sites"] = ["nose"]
    nose = _write(tmp_path, "nose.json", json.dumps(d))
    assert main(["reach", "--scene", nose]) == 2
    err = capsys.readouterr().err
    assert "nose.json: sites[0]: expected one of ['hand', 'wrist', 'elbow'], got 'nose'" in err
    obs = _write(tmp_path, "obs.csv", "x,y,z\n0.1,0.2,0.8\n")
    assert main(["reach", "--scene", scene_file, "--target", "1,1", "--observations", obs]) == 2
    assert "exclude each other" in capsys.readouterr().err


def test_bad_input_in_a_fresh_process_has_no_traceback():
    entry = "import sys; from ppl_ige.models.cli import main; sys.exit(main())"
    p = subprocess.run([sys.executable, "-c", entry, "reach", "--target", "4,0"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and p.stdout == ""
    assert len(p.stderr.strip().splitlines()) == 1 and "off the 4x4 grid" in p.stderr


def test_observations_in_millimetres_are_rejected(tmp_path, capsys):
    path = tmp_path / "mm.csv"
    path.write_text("x,y,z\n140,260,840\n141,261,840\n")
    assert main(["reach", "--observations", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "metres" in err and len(err.splitlines()) == 1
