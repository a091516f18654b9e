"""Fuzzing every command's options (issue 16): whatever a user types, ``ppl-ige`` exits 0 with valid
output or 2 with one ``error:`` line, never a traceback, never past a time bound set by the input's size.

Each property draws a command line from that command's options: each option is left out, given a
valid value (bounded so a valid run stays cheap: small scenes, few rounds, particles, iterations) or a
wild one (huge, tiny, negative, NaN, infinity, 1e308, 1e400, text, empty, another option's name),
in any order, sometimes with its value missing at the end. The wild values must be refused quickly.

``--workers`` of batch and sweep is fuzzed with 0 (in this process) and values that are not numbers:
an accepted large worker count would start that many processes on a shared machine (a finding of
its own, in the regression table, not exercised here).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import harness
from tests.fuzz.harness import assert_contract, examples

_TEXT = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)

WILD = st.one_of(
    st.sampled_from(
        [
            "",
            " ",
            "nan",
            "NaN",
            "-nan",
            "inf",
            "-inf",
            "Infinity",
            "1e308",
            "-1e308",
            "1e400",
            "-1e400",
            "-1",
            "0",
            "-0",
            "1e9",
            "1000000000",
            "99999999999999999999",
            "1e-300",
            "-1e-300",
            "abc",
            "0x10",
            "1_000",
            "3.5",
            "\u0661\u0662",
            "--json",
            "-",
            "None",
            "[]",
            "{}",
            "1,2,3",
            "0:0",
            ":",
            "a" * 5000,
        ]
    ),
    st.integers(-(10**15), 10**15).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    _TEXT,
)
"""Values no option should accept blindly (a few are valid for some options: that is fine)."""


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    """Valid input files (small: 20-frame reaching scene, the 90-frame lot), a BToM data copy, a
    recorded match, the gymnasium reacher with 4 targets, and some wrong ones."""
    d = tmp_path_factory.mktemp("fuzz_options")
    (d / "scene.json").write_text(json.dumps(harness.reach_scene(20)))
    (d / "lot.json").write_text(json.dumps(harness.park_scene()))
    (d / "hand.csv").write_text(harness.hand_csv(10))
    (d / "car.csv").write_text(harness.car_csv(6))
    (d / "people.csv").write_text(harness.people_csv(2))
    (d / "match.json").write_text(harness.recorded_match(2))
    harness.copy_btom_data(d / "btom")
    (d / "recordings").mkdir()
    (d / "recordings" / "a.csv").write_text(harness.hand_csv(8))
    (d / "recordings" / "b.csv").write_text(harness.hand_csv(5))
    (d / "drives").mkdir()
    (d / "drives" / "a.csv").write_text(harness.car_csv(5))
    gym = Path(__import__("gymnasium").__file__).parent / "envs" / "mujoco" / "assets" / "reacher.xml"
    shutil.copy(gym, d / "reacher.xml")
    (d / "targets.csv").write_text("x,y,z\n0.15,0.05,0.01\n0.0,0.15,0.01\n-0.1,0.1,0.01\n0.12,-0.08,0.01\n")
    (d / "start.csv").write_text("joint1\n0.5\n")
    (d / "empty").mkdir()
    (d / "text.txt").write_text("hello\n")
    suffix = {
        "reacher": "xml",
        "hand": "csv",
        "car": "csv",
        "people": "csv",
        "targets": "csv",
        "start": "csv",
    }
    names = ["scene", "lot", "hand", "car", "people", "match", "targets", "start", "reacher"]
    files = {n: str(d / f"{n}.{suffix.get(n, 'json')}") for n in names}
    return {
        **files,
        "dir": str(d),
        "btom": str(d / "btom"),
        "recordings": str(d / "recordings"),
        "drives": str(d / "drives"),
        "empty": str(d / "empty"),
        "text": str(d / "text.txt"),
        "missing": str(d / "missing.json"),
        "release": str(harness.BTOM_RELEASE),
    }


def wrong_files(p) -> st.SearchStrategy:
    """Paths that are not the file an option wants: missing, a folder, another format, text."""
    return st.sampled_from(
        [
            p["missing"],
            p["empty"],
            p["text"],
            p["hand"],
            p["scene"],
            p["match"],
            p["dir"] + "/nowhere/x.json",
            "",
        ]
    )


def plot_values(p) -> st.SearchStrategy:
    """``--plot`` values: valid (with or without suffix) and not (a folder, a missing folder, .txt)."""
    d = p["dir"]
    return st.sampled_from(
        [
            f"{d}/fig.png",
            f"{d}/fig",
            f"{d}/fig.svg",
            f"{d}/fig.pdf",
            d,
            f"{d}/missing/f.png",
            f"{d}/fig.txt",
            "",
            f"{d}/fig.PNG",
            f"{d}/.png",
        ]
    )


def out_values(p) -> st.SearchStrategy:
    """``--out``/``--per-frame`` values: fresh files (the name unique per draw) or not writable ones."""
    d = p["dir"]
    fresh = st.integers(0, 10**9).map(lambda n: f"{d}/out_{n}.csv")
    return st.one_of(
        fresh, fresh.map(lambda s: s[:-4]), st.sampled_from([d, f"{d}/missing/o.csv", f"{d}/o.txt", ""])
    )


def command_line(head: list, spec: dict, flags: tuple = ()) -> st.SearchStrategy:
    """``head`` then, in any order, some of ``spec``'s options (option -> strategy of its valid
    values; each drawn valid or :data:`WILD`) and of ``flags``; sometimes one option last with no value.

    A draw is all valid (a quarter of them, so valid runs are exercised too), mixed, or all wild."""

    @st.composite
    def build(draw):
        tokens = []
        mode = draw(st.sampled_from(["valid", "mixed", "mixed", "wild"]))
        kinds = {
            "valid": ["absent", "valid"],
            "mixed": ["absent", "absent", "valid", "valid", "wild"],
            "wild": ["absent", "wild"],
        }[mode]
        for option, valid in spec.items():
            kind = draw(st.sampled_from(kinds))
            if kind != "absent":
                value = draw(valid if kind == "valid" else WILD)
                tokens.append([option, value])
        for flag in flags:
            if draw(st.booleans()):
                tokens.append([flag])
        tokens = draw(st.permutations(tokens)) if tokens else []
        argv = list(head) + [t for group in tokens for t in group]
        if spec and draw(st.integers(0, 9)) == 0:
            argv.append(draw(st.sampled_from(sorted(spec))))
        return argv

    return build()


def check(argv, *, stdin=None, files=()):
    """Run ``argv`` and assert the contract; a successful ``--plot`` wrote the path it was given
    (with .png added where it had no suffix)."""
    result = harness.run(argv, files=files, stdin=stdin)
    assert_contract(result, json_output="--json" in argv)
    if result.status == 0 and "--plot" in argv[:-1]:
        plot = Path(harness.scratch_dir()) / argv[len(argv) - 1 - argv[::-1].index("--plot") + 1]
        written = plot if plot.suffix else plot.with_name(plot.name + ".png")
        assert written.is_file(), f"--plot {plot}: no figure at {written}\n{result.describe()}"
    return result


SEEDS = st.integers(0, 2**31).map(str)
METHODS = st.sampled_from(["enumerate", "importance", "smc"])
PARTICLES = st.integers(20, 300).map(str)


def reach_spec(p):
    return {
        "--seed": SEEDS,
        "--plot": plot_values(p),
        "--scene": st.just(p["scene"]) | wrong_files(p),
        "--target": st.tuples(st.integers(0, 3), st.integers(0, 3)).map(lambda rc: f"{rc[0]},{rc[1]}"),
        "--observations": st.just(p["hand"]) | wrong_files(p),
        "--method": METHODS,
        "--particles": PARTICLES,
        "--timing": st.sampled_from(["free", "fixed", "continuous"]),
        "--duration": st.floats(0.35, 1.6).map(repr),
        "--onset": st.floats(0, 0.6).map(repr),
        "--stream": st.sampled_from(["-", "lsl:nothing"]),
        "--goals": st.sampled_from(["grid", "continuous"]),
    }


@given(data=st.data())
@settings(max_examples=examples(12))
def test_reach_options(paths, data):
    """reach: every option (scene, target, observations, inference, timing, stream, goals, plot)."""
    argv = data.draw(command_line(["reach"], reach_spec(paths), ("--json", "--allow-unreachable")))
    check(argv, stdin=harness.hand_csv(5), files=[paths["scene"], paths["hand"]])


@given(data=st.data())
@settings(max_examples=examples(6))
def test_reach_mjcf_options(paths, data):
    """reach --mjcf: the user's model's options (site, targets, start, frame-skip, horizon)."""
    p = paths
    spec = {
        "--mjcf": st.just(p["reacher"]) | wrong_files(p),
        "--site": st.sampled_from(["fingertip", "body1"]),
        "--targets": st.just(p["targets"]) | wrong_files(p),
        "--start": st.just(p["start"]) | wrong_files(p),
        "--frame-skip": st.integers(1, 3).map(str),
        "--horizon": st.integers(20, 40).map(str),
        "--target": st.integers(0, 3).map(str),
        "--observations": st.just(p["hand"]),
    }
    argv = data.draw(
        command_line(
            [
                "reach",
                "--mjcf",
                p["reacher"],
                "--site",
                "fingertip",
                "--targets",
                p["targets"],
                "--horizon",
                "30",
            ],
            spec,
            ("--json",),
        )
    )
    check(argv, files=[p["reacher"], p["targets"]])


@given(data=st.data())
@settings(max_examples=examples(8))
def test_park_options(paths, data):
    """park: scene, spot, inference, timing, stream, plot."""
    p = paths
    spec = {
        "--seed": SEEDS,
        "--plot": plot_values(p),
        "--scene": st.just(p["lot"]) | wrong_files(p),
        "--spot": st.integers(0, 5).map(str),
        "--method": METHODS,
        "--particles": PARTICLES,
        "--timing": st.sampled_from(["free", "fixed", "continuous"]),
        "--duration": st.floats(0.5, 1.5).map(repr),
        "--stream": st.sampled_from(["-", "lsl:nothing"]),
    }
    argv = data.draw(command_line(["park", "--scene", p["lot"]], spec, ("--json", "--allow-unreachable")))
    check(argv, stdin=harness.car_csv(4), files=[p["lot"]])


@given(data=st.data())
@settings(max_examples=examples(12))
def test_food_trucks_options(paths, data):
    """food-trucks: experiment, scenario, beta, model, world, layout, path, data, people, boot."""
    p = paths
    spec = {
        "--plot": plot_values(p),
        "--experiment": st.sampled_from(["1", "2"]),
        "--scenario": st.integers(1, 19).map(str),
        "--beta": st.floats(0.1, 10).map(repr),
        "--model": st.sampled_from(["btom", "true-belief", "no-cost"]),
        "--world": st.sampled_from(["L", "M", "none"]),
        "--layout": st.sampled_from(["1", "2", "3"]),
        "--path": st.sampled_from(["2,2 1,2 1,3 1,4 2,4 3,4", "2,2 2,3 eat", "2,2"]),
        "--data": st.just(p["btom"]) | wrong_files(p),
        "--people": st.just(p["people"]) | wrong_files(p),
        "--boot": st.integers(1, 10).map(str),
        "--seed": SEEDS,
    }
    argv = data.draw(command_line(["food-trucks", "--data", p["btom"]], spec, ("--json", "--compare-people")))
    if "--compare-people" in argv and "--boot" not in argv:
        argv += ["--boot", "5"]  # the default 1000 resamples are valid but slow; wild --boot still drawn
    check(argv, files=[p["btom"], p["people"]])


@given(data=st.data())
@settings(max_examples=examples(14))
def test_grid_game_options(paths, data):
    """grid-game: game, rounds, lesion, beta, norm bonus, observe, seed, plot."""
    p = paths
    spec = {
        "--seed": SEEDS,
        "--plot": plot_values(p),
        "--rounds": st.integers(1, 4).map(str),
        "--lesion": st.sampled_from(["only-cooperate", "only-compete"]),
        "--beta": st.floats(0, 20).map(repr),
        "--norm-bonus": st.floats(0, 2).map(repr),
        "--observe": st.just(p["match"]) | wrong_files(p),
    }
    game = data.draw(st.sampled_from(["A", "B", "C", "D"]) | WILD)
    argv = data.draw(command_line(["grid-game", game], spec, ("--json",)))
    check(argv, files=[p["match"]])


@given(data=st.data())
@settings(max_examples=examples(5))
def test_coordinate_reach_options(paths, data):
    """coordinate-reach: replan-every, seed, plot."""
    p = paths
    spec = {"--seed": SEEDS, "--plot": plot_values(p), "--replan-every": st.integers(5, 60).map(str)}
    check(data.draw(command_line(["coordinate-reach"], spec, ("--json",))))


@given(data=st.data())
@settings(max_examples=examples(10))
def test_manipulate_options(paths, data):
    """manipulate: hand, task, iterations, samples, horizon, direction, angle, pose, turn, sensor noise
    (valid runs: 1-2 iterations and samples, the ADROIT hand on 5-8 steps; wild counts such as
    1000000000 must be refused, not run)."""
    spec = {
        "--seed": SEEDS,
        "--hand": st.sampled_from(["toy", "adroit"]),
        "--task": st.sampled_from(["twirl", "hold", "reorient"]),
        "--horizon": st.sampled_from(["5", "8"]),
        "--turn": st.sampled_from(["yaw+", "pitch-"]),
        "--sensor-noise": st.sampled_from(["0.002", "0.01"]),
        "--iterations": st.sampled_from(["1", "2"]),
        "--samples": st.sampled_from(["1", "2"]),
        "--direction": st.sampled_from(["ccw", "cw"]),
        "--angle": st.sampled_from(["0.4", "0.8"]),
        "--pose": st.sampled_from(["spread", "curl", "hook"]),
    }
    argv = data.draw(command_line(["manipulate"], spec, ("--json",)))
    argv += [] if "--iterations" in argv else ["--iterations", "1"]
    argv += [] if "--samples" in argv else ["--samples", "1"]
    argv += [] if "--horizon" in argv else ["--horizon", "8"]
    check(argv)


def batch_spec(p, body):
    recordings = p["recordings"] if body == "reach" else p["drives"]
    scene = p["scene"] if body == "reach" else p["lot"]
    return {
        "--seed": SEEDS,
        "--observations": st.sampled_from([recordings, recordings + "/*.csv"]) | wrong_files(p),
        "--scene": st.just(scene) | wrong_files(p),
        "--per-frame": out_values(p),
        "--method": METHODS,
        "--particles": PARTICLES,
        "--timing": st.sampled_from(["free", "fixed"]),
        "--out": out_values(p),
        "--scheduler": st.sampled_from(["", "not an address"]),
        "--workers": st.just("0"),
        "--chunk": st.integers(1, 3).map(str),
    }


@given(data=st.data(), body=st.sampled_from(["reach", "park"]))
@settings(max_examples=examples(8))
def test_batch_options(paths, data, body):
    """batch reach|park: observations (folder, glob, wrong), scene, per-frame, inference, out, resume."""
    p = paths
    scene = p["scene"] if body == "reach" else p["lot"]
    head = ["batch", body, "--workers", "0", "--scene", scene, "--out", f"{p['dir']}/batch_{body}.csv"]
    argv = data.draw(command_line(head, batch_spec(p, body), ("--json", "--resume", "--overwrite")))
    check(argv, files=[scene, p["recordings"]])


@given(data=st.data())
@settings(max_examples=examples(10))
def test_sweep_grid_game_options(paths, data):
    """sweep grid-game: games, seeds, rounds, lesion, beta, norm bonus, out, resume, chunk."""
    p = paths
    spec = {
        "--seed": SEEDS,
        "--games": st.sampled_from(["A", "A,B", "C,D", "B"]),
        "--seeds": st.sampled_from(["0:2", "0,3", "5:7", "1"]),
        "--rounds": st.integers(1, 3).map(str),
        "--lesion": st.sampled_from(["only-cooperate", "only-compete"]),
        "--beta": st.floats(0, 10).map(repr),
        "--norm-bonus": st.floats(0, 1).map(repr),
        "--out": out_values(p),
        "--workers": st.just("0"),
        "--chunk": st.integers(1, 3).map(str),
    }
    head = [
        "sweep",
        "grid-game",
        "--workers",
        "0",
        "--seeds",
        "0:2",
        "--rounds",
        "2",
        "--out",
        f"{p['dir']}/sg.csv",
    ]
    check(data.draw(command_line(head, spec, ("--json", "--resume", "--overwrite"))))


@given(data=st.data())
@settings(max_examples=examples(8))
def test_sweep_food_trucks_options(paths, data):
    """sweep food-trucks: experiment, betas (lists, ranges), models, data, boot, out, resume."""
    p = paths
    spec = {
        "--seed": SEEDS,
        "--experiment": st.sampled_from(["1", "2"]),
        "--beta": st.sampled_from(["1,2", "1:2:0.5", "2.5", "0.5:1:0.5"]),
        "--model": st.sampled_from(["all", "btom", "btom,no-cost"]),
        "--data": st.just(p["btom"]) | wrong_files(p),
        "--boot": st.integers(0, 3).map(str),
        "--out": out_values(p),
        "--workers": st.just("0"),
        "--chunk": st.integers(1, 3).map(str),
    }
    head = [
        "sweep",
        "food-trucks",
        "--workers",
        "0",
        "--experiment",
        "2",
        "--beta",
        "1,2",
        "--model",
        "btom",
        "--data",
        p["btom"],
        "--out",
        f"{p['dir']}/sf.csv",
    ]
    check(data.draw(command_line(head, spec, ("--json", "--resume", "--overwrite"))), files=[p["btom"]])


@given(data=st.data())
@settings(max_examples=examples(5))
def test_data_fetch_options(paths, data, tmp_path_factory):
    """data fetch: --from (the release, or folders that are not it), --dest, --url (never the network:
    an address that refuses at once, or not an address)."""
    p = paths
    dest = str(tmp_path_factory.mktemp("fetch"))
    spec = {
        "--from": st.just(p["release"]) | wrong_files(p),
        "--dest": st.just(dest) | wrong_files(p),
        "--url": st.sampled_from(["http://127.0.0.1:9/x.zip", "not a url", "file:///nonexistent.zip", ""]),
    }
    argv = data.draw(command_line(["data", "fetch", "--url", "http://127.0.0.1:9/x.zip"], spec, ("--json",)))
    check(argv, files=[p["release"]])


COMMANDS = [
    "reach",
    "park",
    "data",
    "food-trucks",
    "grid-game",
    "coordinate-reach",
    "manipulate",
    "batch",
    "sweep",
    "fetch",
    "-h",
    "--help",
    "--json",
    "--version",
]


@given(argv=st.lists(st.sampled_from(COMMANDS) | WILD, max_size=4))
@settings(max_examples=examples(10))
def test_any_command_line(argv):
    """ppl-ige with no command, an unknown command, or random words: help (exit 0) or one error line."""
    if argv and argv[0] in ("coordinate-reach", "manipulate", "reach", "park", "food-trucks"):
        argv = argv[:1] + ["--no-such-option"] + argv[1:]  # their valid runs are fuzzed above (and slow)
    check(argv)
