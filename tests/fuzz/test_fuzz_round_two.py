"""Bad input, round two (issue 30): one class per failure the second probe found, each drawn with
values other than the issue's, through the command line in this process (the harness's contract:
exit 0, or 2 with one ``error:`` line, never a traceback). This module: tracebacks, unbounded work
and silently wrong answers; ``test_fuzz_round_two_outputs.py``: secrets, writers, unhelpful
messages and Ctrl-C.

- tracebacks: an MJCF timestep that is zero, negative or tiny (directly and through a scene file
  in ``batch``); seeds past the range every method accepts;
- unbounded work: a device, a named pipe or an oversized file as any input; frame-skip x horizon
  past the simulation-step budget; a horizon past its bound;
- silently wrong: ratings off the experiment's scale (or a declared one), all equal, or missing a
  scenario (refused before any model runs); ``--resume`` without its run record; a start pose
  outside a joint's range; ``--particles`` where no particle is drawn (one warning).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import harness
from tests.fuzz.harness import assert_contract, examples
from tests.fuzz.round_two import fresh, make_files, reach_mjcf, refused, with_timestep


@pytest.fixture(scope="module")
def p(tmp_path_factory):
    """The files of :func:`tests.fuzz.round_two.make_files`."""
    return make_files(tmp_path_factory.mktemp("round_two"))


# --- tracebacks ---------------------------------------------------------------------------------

@given(ts=st.sampled_from(["0.0", "-0.002", "-1e-5", "-3"]))
@settings(max_examples=examples(3))
def test_a_timestep_that_is_not_positive_is_one_line(p, ts):
    refused(reach_mjcf(p, mjcf=with_timestep(p, ts)), "timestep", "positive")


@given(ts=st.sampled_from(["1e-8", "3e-9", "5e-7"]))
@settings(max_examples=examples(2))
def test_a_tiny_timestep_is_refused_before_planning(p, ts):
    """The default frame-skip (10 ms of steps) of a tiny timestep passes the simulation budget."""
    refused(reach_mjcf(p, mjcf=with_timestep(p, ts)), "simulation steps", "PPL_IGE_STEP_BUDGET",
            "--frame-skip")


def test_a_bad_timestep_through_a_batch_scene_file_is_one_line(p):
    scene = fresh(p, "scene.json")
    scene.write_text(json.dumps({"mjcf": with_timestep(p, "-0.004"), "site": "fingertip",
                                 "targets": [[0.1, 0.1, 0.01]], "horizon": 20}))
    out = scene.with_name("out.csv")
    refused(["batch", "reach", "--observations", p["recordings"], "--scene", str(scene), "--out", str(out),
             "--workers", "0"], "timestep")
    assert not list(out.parent.glob("out.csv*")), "a refused batch wrote files"


@given(seed=st.integers(2**32, 2**70), method=st.sampled_from(["smc", "importance", "enumerate"]))
@settings(max_examples=examples(3))
def test_seeds_past_every_methods_range_are_refused(p, seed, method):
    refused(reach_mjcf(p, "--seed", str(seed), "--method", method), "--seed", "4,294,967,295")


# --- unbounded work -----------------------------------------------------------------------------

SPECIAL = ["/dev/zero", "/dev/urandom", "/dev/null", "fifo"]


@given(option=st.sampled_from(["--observations", "--targets", "--scene", "--start"]),
       special=st.sampled_from(SPECIAL))
@settings(max_examples=examples(5))
def test_devices_and_pipes_are_refused_unread(p, option, special):
    """An endless device or a pipe with no writer (which would block) is refused before reading."""
    path = p["fifo"] if special == "fifo" else special
    if option == "--scene":
        argv = ["reach", "--scene", path]
    elif option == "--observations":
        argv = reach_mjcf(p, "--observations", path)
    elif option == "--targets":
        argv = ["reach", "--mjcf", p["reacher"], "--site", "fingertip", "--targets", path]
    else:
        argv = reach_mjcf(p, "--start", path)
    refused(argv, option, path, "not a regular file")


def test_people_from_a_device_is_refused(p):
    refused(["food-trucks", "--experiment", "2", "--compare-people", "--people", "/dev/zero", "--data",
             str(harness.BTOM_DATA)], "/dev/zero", "not a regular file")


@given(rows=st.integers(400, 3000))
@settings(max_examples=examples(2))
def test_a_file_far_larger_than_its_rows_stops_at_the_cap(p, rows):
    """Targets (at most 256 rows) padded with blank lines: the cap derived from the row limit."""
    path = fresh(p, "targets.csv")
    path.write_text("x,y,z\n0.1,0.1,0.01\n" + ("\n" + " " * 200) * rows * 8)
    refused(["reach", "--mjcf", p["reacher"], "--site", "fingertip", "--targets", str(path)], "--targets",
            "more than the", "targets a model may have", "not read further")


@given(frame_skip=st.integers(5_000, 10**12), horizon=st.integers(20, 40))
@settings(max_examples=examples(3))
def test_frame_skip_times_horizon_is_bounded(p, frame_skip, horizon):
    argv = ["reach", "--mjcf", p["reacher"], "--site", "fingertip", "--targets", p["targets"],
            "--frame-skip", str(frame_skip), "--horizon", str(horizon)]
    refused(argv, f"{frame_skip:,}", "PPL_IGE_STEP_BUDGET")


@given(horizon=st.integers(5_001, 10**12))
@settings(max_examples=examples(3))
def test_the_horizon_is_bounded(p, horizon):
    argv = ["reach", "--mjcf", p["reacher"], "--site", "fingertip", "--targets", p["targets"],
            "--horizon", str(horizon), "--frame-skip", "1"]
    refused(argv, "horizon", "5,000")


# --- silently wrong -----------------------------------------------------------------------------

def _people_with(p, rating: str, count: int = 1) -> str:
    rows = Path(p["people"]).read_text().splitlines()
    body = [r.rsplit(",", 1)[0] + "," + rating if i < count else r for i, r in enumerate(rows[1:])]
    path = fresh(p, "people.csv")
    path.write_text("\n".join([rows[0], *body]) + "\n")
    return str(path)


def _compare(p, people, *extra):
    return ["food-trucks", "--experiment", "2", "--compare-people", "--people", people, "--boot", "1",
            "--data", str(harness.BTOM_DATA), *extra]


@pytest.fixture
def no_models(monkeypatch):
    """Fail if the comparison's models run: the checks before them must refuse the input."""
    import ppl_ige.models.btom.people.comparison as pc

    monkeypatch.setattr(pc, "compare_with_people", lambda *a, **k: pytest.fail("the models ran first"))


@given(rating=st.sampled_from(["10.5", "11", "-0.25", "1000", "-7"]))
@settings(max_examples=examples(3))
def test_ratings_off_the_scale_are_refused(p, no_models, rating):
    refused(_compare(p, _people_with(p, rating, 3)), "outside Experiment 2's scale 0..10", "--people-scale")


def test_a_declared_scale_is_checked_and_mapped(p, no_models):
    people = _people_with(p, "9")
    refused(_compare(p, people, "--people-scale", "1:7"), "outside the declared scale 1..7")
    refused(_compare(p, people, "--people-scale", "5:5"), "--people-scale", "LOW < HIGH")


def test_a_declared_scale_maps_onto_the_experiments():
    """Ratings on 1..7 declared as such equal the same judgments on 0..10 (the map is exact)."""
    import numpy as np

    from ppl_ige.models.btom.data import check_people
    from ppl_ige.models.btom.data.judgments import People

    rng = np.random.default_rng(3)
    on_10 = rng.integers(0, 11, size=(4, 19, 6)).astype(float)
    on_7 = 1 + on_10 * 6 / 10
    people = People(experiment=2, ratings={"world": on_7}, scenarios=tuple(range(1, 20)),
                    options={"world": tuple(f"w{k}" for k in range(1, 7))}, subjects=("a", "b", "c", "d"))
    mapped = check_people(people, "lab.csv", (1.0, 7.0))
    np.testing.assert_allclose(mapped.ratings["world"], on_10, atol=1e-12)


def test_all_equal_ratings_and_a_missing_scenario_are_refused_before_any_model(p, no_models):
    rows = Path(p["people"]).read_text().splitlines()
    same = fresh(p, "same.csv")
    same.write_text("\n".join([rows[0]] + [r.rsplit(",", 1)[0] + ",3" for r in rows[1:]]) + "\n")
    refused(_compare(p, str(same)), "every world rating is 3", "vary")
    gap = fresh(p, "gap.csv")
    gap.write_text("\n".join([rows[0]] + [r for r in rows[1:] if r.split(",")[1] != "11"]) + "\n")
    refused(_compare(p, str(gap)), "no ratings of scenario 11", "1..19")


def test_resume_without_its_run_record_is_refused(p):
    out = fresh(p, "runs.csv")
    argv = ["batch", "reach", "--observations", p["recordings"], "--out", str(out), "--workers", "0",
            "--timing", "fixed"]
    out.write_text("file,frames\nx.csv,3\n")
    refused([*argv, "--resume"], "--resume", "runs.csv.run.json", "--overwrite")


@given(joint=st.sampled_from(["joint1"]), value=st.floats(3.01, 50) | st.floats(-50, -3.01))
@settings(max_examples=examples(3))
def test_a_start_outside_a_joints_range_names_the_joint(p, joint, value):
    start = fresh(p, "start.csv")
    start.write_text(f"{joint}\n{value!r}\n")
    refused(reach_mjcf(p, "--start", str(start)), f"joint {joint!r}", "outside its range")


@pytest.mark.parametrize("extra, warned", [
    (("--particles", "500"), 1),
    (("--part", "500"), 1),                                    # argparse's abbreviation is the option too
    (("--particles=300", "--method", "enumerate"), 1),
    (("--particles", "500", "--method", "smc"), 0),
    ((), 0),
])
def test_particles_with_enumeration_are_warned_once(p, monkeypatch, extra, warned):
    """The warning comes from the command line (before the command runs: here a stand-in that
    records the options it was given, so no planning is needed)."""
    import ppl_ige.models.reaching.command as reach

    seen = []
    monkeypatch.setattr(reach, "run", lambda args: seen.append(args.particles) or print("ran") or 0)
    result = harness.run(reach_mjcf(p, *extra))
    assert_contract(result, json_output=False)
    lines = [s for s in result.err.splitlines() if "--particles is not used by --method enumerate" in s]
    assert result.status == 0 and len(seen) == 1 and len(lines) == warned, result.describe()


@pytest.mark.parametrize("argv, warned", [
    (["reach", "--observations", "HAND", "--seed", "7"], "--seed is not used here"),
    (["reach", "--observations", "HAND", "--seed", "7", "--method", "smc"], None),
    (["reach", "--seed", "7"], None),                                  # it seeds the simulated reach
    (["park", "--stream", "--seed", "3"], "--seed is not used here"),
    (["grid-game", "A", "--observe", "MATCH", "--seed", "2"], "--seed is not used with --observe"),
    (["grid-game", "A", "--seed", "2"], None),
    (["food-trucks", "--scenario", "1", "--seed", "4"], "--seed is the bootstrap's seed"),
    (["food-trucks", "--scenario", "1", "--boot", "9"], "--boot is used with --compare-people only"),
    (["food-trucks", "--compare-people", "--boot", "9", "--seed", "4"], None),
    (["batch", "reach", "--observations", "HAND", "--out", "OUT", "--seed", "5"], "--seed is not used by"),
    (["batch", "reach", "--observations", "HAND", "--out", "OUT", "--workers", "0", "--chunk", "3"],
     "--chunk is not used with --workers 0"),
    (["sweep", "grid-game", "--seeds", "0:2", "--out", "OUT", "--workers", "2", "--chunk", "3"], None),
    (["fit", "food-trucks", "--out", "FIT", "--chains", "3"], "--chains is not used by --method svi"),
    (["fit", "food-trucks", "--out", "FIT", "--chains", "3", "--method", "nuts"], None),
    (["fit", "food-trucks", "--out", "FIT", "--processes", "2"], "--processes is not used by --method svi"),
    (["fit", "food-trucks", "--out", "FIT", "--processes", "2", "--method", "nuts"], None),
    (["fit", "reach", "--demonstrations", "HAND", "--targets", "HAND", "--out", "FIT", "--method", "map",
      "--samples", "40"], "--samples is not used by --method map"),
])
def test_options_a_setting_does_not_use_are_warned_once(p, monkeypatch, argv, warned):
    """Each option the chosen setting ignores is one ``warning:`` line, once, before the command
    runs (here a stand-in that records that it ran, so no planning is needed); a used one none."""
    import importlib

    where = {"reach": ("reaching.command", "run"), "park": ("parking.command", "run"),
             "grid-game": ("grid_games.command", "run"), "food-trucks": ("btom.command", "run"),
             "batch": ("batch.recordings_command", "run"), "sweep": ("batch.sweep_command", "run_grid_games"),
             "fit": ("btom.fit_command" if argv[1] == "food-trucks" else "reaching.fit_command", "run")}
    name, function = where[argv[0]]
    module = importlib.import_module(f"ppl_ige.models.{name}")
    ran = []
    monkeypatch.setattr(module, function, lambda args: ran.append(1) or print("ran") or 0)
    files = {"HAND": p["hand"], "MATCH": p["hand"], "OUT": str(fresh(p, "out.csv")),
             "FIT": str(fresh(p, "f.json"))}
    argv = [files.get(a, a) for a in argv]
    result = harness.run(argv)
    assert_contract(result, json_output=False)
    lines = [s for s in result.err.splitlines() if s.startswith("warning: ")]
    assert result.status == 0 and ran == [1], result.describe()
    if warned is None:
        assert lines == [], result.describe()
    else:
        assert len(lines) == 1 and warned in lines[0], result.describe()
