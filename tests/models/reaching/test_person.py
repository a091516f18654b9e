"""A person's reaching hand: the body against closed forms, the scene and its files, goal
inference on reaches the model did not generate (minimum jerk), the command line, batch and
stream agreeing with ``reach``, and bad input."""

from __future__ import annotations

import io
import json

import mujoco
import numpy as np
import pytest

from ppl_ige.models.cli import main
from ppl_ige.models.reaching.minimum_jerk import minimum_jerk_reach
from ppl_ige.models.reaching.person_data import PersonDataError, read_demonstrations, read_items
from ppl_ige.models.reaching.person_scene import PersonScene, table_normal
from ppl_ige.physics.point_hand import PointHandDescription, build_point_hand, frame_skip_for

# six items on a tilted table, in centimetres, in a camera's frame where y is roughly up
ITEMS_CM = np.array(
    [
        [23.7, -4.4, 86.1],
        [15.4, -5.3, 60.3],
        [28.0, -5.5, 74.2],
        [-26.4, -4.9, 71.5],
        [-14.5, -8.7, 51.8],
        [-1.1, -6.1, 55.2],
    ]
)
START_CM = np.array([-9.5, -6.2, 76.4])
RATE = 20.0


def _recording(item: int, duration_s: float, onset_s: float, seed: int, noise_cm: float = 0.8):
    """A minimum-jerk reach (Flash & Hogan 1985: not the model's own plans) in centimetres."""
    y, _ = minimum_jerk_reach(START_CM, ITEMS_CM[item], duration_s, onset_s, 0.3, 1 / RATE, noise_cm, seed)
    return y


def _write_csv(path, rows, header="x,y,z"):
    path.write_text(
        header + "\n" + "\n".join(",".join("" if np.isnan(v) else f"{v:.4f}" for v in r) for r in rows) + "\n"
    )
    return str(path)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("person")
    (d / "items.csv").write_text(
        "name,x,y,z\n" + "\n".join(f"item{k},{x},{y},{z}" for k, (x, y, z) in enumerate(ITEMS_CM)) + "\n"
    )
    recs = d / "recordings"
    recs.mkdir()
    rows = ["file,split,item"]
    for i, (item, dur, onset) in enumerate(
        [(0, 0.9, 0.2), (4, 1.1, 0.1), (2, 0.8, 0.3), (3, 1.2, 0.2), (5, 0.7, 0.15), (1, 1.0, 0.25)]
    ):
        _write_csv(recs / f"r{i}.csv", _recording(item, dur, onset, seed=i))
        rows.append(f"recordings/r{i}.csv,{'train' if i < 4 else 'valid'},{item}")
    rows.append("recordings/r0.csv,other,")  # not a reach to an item: left out
    (d / "demos.csv").write_text("\n".join(rows) + "\n")
    return {
        "dir": d,
        "items": str(d / "items.csv"),
        "demos": str(d / "demos.csv"),
        "rec": str(recs / "r1.csv"),
    }


def run_json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def fails(capsys, *argv) -> str:
    assert main(list(argv)) == 2
    out = capsys.readouterr()
    err = out.err.strip()
    assert out.out == "" and len(err.splitlines()) == 1, err
    return err


# --- the body ------------------------------------------------------------------------------------


def test_the_muscle_filter_and_the_terminal_velocity_follow_their_closed_forms():
    hand = PointHandDescription(mass=1.0, damping=10.0, muscle_tau=0.04, max_force=40.0)
    body = build_point_hand(hand, [0.1, -0.2, 0.3], 20, 20)
    assert (body.nq, body.nv, body.na, body.nu) == (3, 3, 3, 3) and body.dt == pytest.approx(0.05)
    m, d = body.model, mujoco.MjData(body.model)
    d.qpos[:] = [0.1, -0.2, 0.3]
    d.ctrl[:] = [1.0, 0.0, -0.5]
    t = 0.0
    for _ in range(200):  # 2 s: the force settles, then the speed
        mujoco.mj_step(m, d)
        t += m.opt.timestep
        if abs(t - 0.04) < 1e-9:  # one time constant: act = 1 - e^-1 (filterexact)
            np.testing.assert_allclose(d.act, np.array([1.0, 0.0, -0.5]) * (1 - np.exp(-1)), rtol=1e-6)
    np.testing.assert_allclose(d.qvel, np.array([1.0, 0.0, -0.5]) * 40.0 / 10.0, rtol=1e-3)  # F / b
    d.qpos[:] = [0.3, 0.1, -0.4]
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.site_xpos[0], [0.3, 0.1, -0.4], atol=1e-12)  # the site is the hand


def test_frame_skip_keeps_steps_under_10_ms():
    assert [frame_skip_for(r) for r in (10, 20, 30, 60)] == [10, 5, 4, 2]
    with pytest.raises(ValueError, match="positive"):
        frame_skip_for(0)


def test_table_normal_recovers_a_tilted_plane_toward_the_camera():
    rng = np.random.default_rng(0)
    normal = np.array([0.1, 0.95, -0.3]) / np.linalg.norm([0.1, 0.95, -0.3])
    u = np.cross(normal, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    centre = np.array([0.0, -0.5, 0.7])  # the camera at the origin lies on the normal's side
    pts = centre + rng.normal(size=(6, 1)) * u + rng.normal(size=(6, 1)) * v
    np.testing.assert_allclose(table_normal(pts), normal, atol=1e-9)
    with pytest.raises(ValueError, match="on a line"):
        table_normal(np.outer(np.arange(4.0), [1.0, 2.0, 0.5]))
    with pytest.raises(ValueError, match="at least 3"):
        table_normal(pts[:2])


# --- goal inference on reaches the model did not make ---------------------------------------------


def test_minimum_jerk_reaches_are_read_before_the_hand_arrives():
    import ppl_ige as ige
    from ppl_ige.models.common.goal_command import timed_plan_and_infer

    scene = PersonScene(
        ITEMS_CM * 0.01, RATE, units="cm", up=tuple(table_normal(ITEMS_CM)), up_source="items"
    )
    right_at_half = 0
    for item in range(6):
        y = _recording(item, 1.0, 0.2, seed=10 + item) * 0.01
        placed = scene.placed(y)
        np.testing.assert_allclose(placed.start, y[:3].mean(0))
        with ige.handlers.cache():
            probs = timed_plan_and_infer(placed, y)["probs"]
        arrival = int(round(1.2 * RATE))
        assert probs[-1].argmax() == item and probs[-1, item] > 0.99
        assert probs[arrival - 4].argmax() == item  # 0.2 s before the hand gets there
        right_at_half += probs[int(round(0.7 * RATE))].argmax() == item
    assert right_at_half >= 5  # half way through the movement


# --- files and bad input -----------------------------------------------------------------------------


def test_items_and_demonstrations_are_read_in_their_units(files):
    items, names = read_items(files["items"], "cm")
    np.testing.assert_allclose(items, ITEMS_CM * 0.01)
    assert names == tuple(f"item{k}" for k in range(6))
    demos = read_demonstrations(files["demos"], 6, "cm", RATE, split="train")
    assert [d.item for d in demos.usable] == [0, 4, 2, 3] and demos.skipped == []
    assert len(read_demonstrations(files["demos"], 6, "cm", RATE).usable) == 6  # no split: all reaches


@pytest.mark.parametrize(
    "row, message",
    [
        ("recordings/missing.csv,train,1", "missing.csv does not exist"),
        ("recordings/r1.csv,train,6", "item 6 is out of range: --targets has 6 items"),
        ("recordings/r1.csv,train,1.5", "item must be a row number"),
    ],
)
def test_a_bad_demonstration_row_names_the_file_and_line(files, tmp_path, row, message):
    table = tmp_path / "demos.csv"
    table.write_text("file,split,item\n" + row + "\n")
    (tmp_path / "recordings").symlink_to(files["dir"] / "recordings")
    with pytest.raises(PersonDataError, match=message) as e:
        read_demonstrations(table, 6, "cm", RATE, split="train")
    assert "line 2" in str(e.value) and str(table) in str(e.value)


def test_short_empty_and_implausible_recordings_are_skipped_with_their_reason(tmp_path):
    _write_csv(tmp_path / "one.csv", [START_CM])
    _write_csv(tmp_path / "nan.csv", np.full((10, 3), np.nan))
    _write_csv(tmp_path / "ok.csv", _recording(2, 0.9, 0.2, seed=3))
    jump = _recording(2, 0.9, 0.2, seed=4)
    jump[10] += 40.0  # a 40 cm jump in one frame: 8 m/s at 20 Hz
    _write_csv(tmp_path / "jump.csv", jump)
    (tmp_path / "demos.csv").write_text("file,item\none.csv,0\nnan.csv,1\nok.csv,2\njump.csv,2\n")
    demos = read_demonstrations(tmp_path / "demos.csv", 6, "cm", RATE)
    assert [d.file for d in demos.usable] == ["ok.csv"]
    reasons = {s["file"]: s["reason"] for s in demos.skipped}
    assert "1 seen frames" in reasons["one.csv"] and "no usable frame" in reasons["nan.csv"]
    assert "wrong --rate" in reasons["jump.csv"]
    (tmp_path / "ok_only.csv").write_text("file,item\nok.csv,2\n")
    with pytest.raises(PersonDataError, match="centimetres read as metres"):
        read_demonstrations(tmp_path / "ok_only.csv", 6, "m", RATE)  # nothing left: an error
    with pytest.raises(PersonDataError, match="metres read as centimetres"):
        _as_metres(tmp_path)


def _as_metres(tmp_path):
    """A recording in metres read as centimetres travels 100 times too little."""
    _write_csv(tmp_path / "metres.csv", _recording(2, 0.9, 0.2, seed=5, noise_cm=0.0) * 0.01)
    (tmp_path / "metres_demos.csv").write_text("file,item\nmetres.csv,2\n")
    read_demonstrations(tmp_path / "metres_demos.csv", 6, "cm", RATE)


# --- the command line -------------------------------------------------------------------------------


def test_reach_with_a_person_gives_one_column_per_item(capsys, files):
    out = run_json(
        capsys,
        "reach",
        "--body",
        "person",
        "--targets",
        files["items"],
        "--units",
        "cm",
        "--rate",
        "20",
        "--observations",
        files["rec"],
    )
    post = np.array(out["posterior"])
    assert post.shape == (out["observed_frames"], 6) and out["items"] == [f"item{k}" for k in range(6)]
    np.testing.assert_allclose(post.sum(-1), 1.0, atol=1e-9)
    assert post[-1].argmax() == 4 and out["units"] == "cm" and out["up_source"] == "items"
    assert out["timing"]["model"] == "free" and not out["fitted"]
    fixed = run_json(
        capsys,
        "reach",
        "--body",
        "person",
        "--targets",
        files["items"],
        "--units",
        "cm",
        "--rate",
        "20",
        "--up",
        "y",
        "--observations",
        files["rec"],
        "--timing",
        "fixed",
    )
    assert fixed["timing"]["model"] == "fixed" and fixed["up"] == [0.0, 1.0, 0.0]


def test_a_person_recording_at_60_hz_with_lost_frames(capsys, tmp_path, files):
    y, _ = minimum_jerk_reach(START_CM, ITEMS_CM[2], 0.9, 0.2, 0.3, 1 / 60, 0.5, 3)
    y[[20, 21, 40]] = np.nan
    path = _write_csv(tmp_path / "lost.csv", y)
    out = run_json(capsys, "reach", "--body", "person", "--targets", files["items"], "--units", "cm",
                   "--rate", "60", "--observations", path)
    post = np.array(out["posterior"])
    assert out["dt"] == pytest.approx(1 / 60) and post.shape == (len(y), 6)
    np.testing.assert_allclose(post[21], post[19], atol=1e-12)    # a lost frame changes nothing
    np.testing.assert_allclose(post[40], post[39], atol=1e-12)
    assert post[-1].argmax() == 2


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--units", "m"], "centimetres read as metres"),
        (["--units", "cm", "--rate", "5"], "--rate must be 10-60"),
        (["--units", "cm", "--up", "0,0,0"], "--up must be"),
    ],
)
def test_reach_with_a_person_refuses_implausible_units_and_rates(capsys, files, extra, message):
    argv = ["reach", "--body", "person", "--targets", files["items"], "--observations", files["rec"]]
    if "--rate" not in extra:
        extra = extra + ["--rate", "20"]
    assert message in fails(capsys, *argv, *extra)


def test_person_options_without_a_person_are_refused(capsys, files):
    assert "for --body person" in fails(capsys, "reach", "--units", "cm")


def test_fit_writes_a_scene_that_reach_batch_and_stream_read_alike(capsys, files, tmp_path, monkeypatch):
    out = tmp_path / "person.json"
    record = run_json(
        capsys,
        "fit",
        "reach",
        "--demonstrations",
        files["demos"],
        "--split",
        "train",
        "--targets",
        files["items"],
        "--units",
        "cm",
        "--rate",
        "20",
        "--out",
        str(out),
        "--samples",
        "20",
    )
    params = record["parameters"]
    assert record["recordings"]["used"] == 4
    for name in ("observation_noise", "control_noise", "fitts_a", "fitts_b", "fitts_log_std"):
        lo, hi = params[name]["interval"]
        assert lo <= params[name]["value"] <= hi, name
    # the recordings' own noise was 0.8 cm: the fit finds it within a factor of two
    assert 0.004 <= params["observation_noise"]["value"] <= 0.016
    # minimum-jerk paths are straight: the bend is a small share of the reach (measured 0.025 and
    # 0.003 from four noisy reaches, their starts noisy too), not a person's (0.12 up, -0.09 aside)
    bend, (lo, hi) = np.array(params["path_bend"]["value"]), np.array(params["path_bend"]["interval"])
    assert np.abs(bend).max() < 0.05 and np.all((lo <= bend) & (bend <= hi))
    assert params["path_bend"]["reaches"] == 4
    scene = PersonScene.load(out)
    assert scene.path_offset is None
    np.testing.assert_allclose(scene.path_bend, params["path_bend"]["value"])
    assert (
        scene.fit is not None
        and scene.units == "cm"
        and scene.observation_noise == params["observation_noise"]["value"]
    )
    one = run_json(capsys, "reach", "--scene", str(out), "--observations", files["rec"])
    assert one["fitted"] and np.array(one["posterior"])[-1].argmax() == 4
    summary, per_frame = tmp_path / "s.csv", tmp_path / "pf.csv"
    assert (
        main(
            [
                "batch",
                "reach",
                "--scene",
                str(out),
                "--observations",
                files["rec"],
                "--out",
                str(summary),
                "--per-frame",
                str(per_frame),
                "--workers",
                "1",
            ]
        )
        == 0
    )
    import pandas as pd

    long = pd.read_csv(per_frame).pivot(index="frame", columns="goal", values="p").to_numpy()
    np.testing.assert_allclose(long, one["posterior"], atol=1e-6)
    lines = open(files["rec"]).read()
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    capsys.readouterr()
    assert main(["reach", "--stream", "--scene", str(out)]) == 0
    streamed = [json.loads(line)["posterior"] for line in capsys.readouterr().out.splitlines()]
    np.testing.assert_allclose(streamed, one["posterior"], atol=1e-6)


def test_a_failed_fit_writes_nothing(capsys, files, tmp_path):
    (tmp_path / "demos.csv").write_text("file,item\nnone.csv,1\n")
    out = tmp_path / "person.json"
    err = fails(
        capsys,
        "fit",
        "reach",
        "--demonstrations",
        str(tmp_path / "demos.csv"),
        "--targets",
        files["items"],
        "--units",
        "cm",
        "--rate",
        "20",
        "--out",
        str(out),
    )
    assert "none.csv does not exist" in err and "line 2" in err
    assert not out.exists() and list(tmp_path.iterdir()) == [tmp_path / "demos.csv"]


def test_a_bent_scene_round_trips_and_refuses_two_via_points(tmp_path):
    items = np.array([[0.3, 0.0, 0.1], [0.1, 0.0, -0.25]])
    scene = PersonScene(items, 20.0, up=(0.0, 1.0, 0.0), path_bend=(0.12, -0.09))
    scene.save(tmp_path / "bent.json")
    back = PersonScene.load(tmp_path / "bent.json")
    assert back.path_bend == (0.12, -0.09) and back.path_offset is None and back.curved
    assert not back.straight().curved
    task = back.placed(np.zeros((5, 3))).task(np.array([0, 1]))
    np.testing.assert_allclose(task.bend, (0.12, -0.09))
    with pytest.raises(ValueError, match="exclude each other"):
        PersonScene(items, 20.0, path_bend=(0.1, 0.0), path_offset=(0.0, 0.01, 0.0))
    with pytest.raises(ValueError, match="path_bend"):
        PersonScene(items, 20.0, path_bend=(1.5, 0.0))
