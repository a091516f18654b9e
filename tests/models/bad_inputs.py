"""Issue 16's 93 unusual inputs, kept as regression cases (``test_bad_input_regressions.py``).

Each :class:`Case` is a command line, the files it needs and the outcome the issue demands:
``("error", text)`` (exit 2, one line on stderr starting ``error: `` and containing ``text``,
case-insensitive; a tuple of texts: any of them) or ``("ok", None)`` (exit 0; with ``--json`` one
JSON object). For the 16 inputs the issue names as failures the outcome is the one it demands, even
where the library does not do it yet.

Placeholders in ``argv``, file names and ``stdin``: ``{tmp}`` the case's folder; ``{scene}`` a valid
20-frame reaching scene, ``{lot}`` the built-in parking lot, ``{hand}`` an observed reach,
``{match}`` a recorded grid-game match, ``{people}`` people's Experiment 2 judgments,
``{reacher}``/``{targets}``/``{start}`` gymnasium's reacher with 4 targets and a start pose (in a
folder the cases share); ``{data}`` a copy of the BToM data in ``{tmp}/data`` (its files overwritten
by ``files`` naming ``{data}/...``). A file name ending in ``/`` is a folder; ``modes`` sets
permissions. File contents ``TRUNCATE:N`` (the data file's first N bytes), ``SET:key=JSON`` (the
data file with one top-level key set) and ``MATCH-TRUNCATE:N`` (the recorded match's first N bytes)
are made by the test. Limits are named by the option (``--particles``), or by their number (the
1,000 frames of a scene), so the last-resort "not enough memory" message does not pass for one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from tests.fuzz.harness import car_csv, hand_csv, reach_scene


@dataclass(frozen=True)
class Case:
    """One regression input. ``category``: named-failure, option, file, path, resource or determinism.
    ``out_contains``: text stdout must contain on success; ``not_contains``: text the error line must
    not contain; ``repeat``: run twice and compare stdout (timings left out)."""

    id: str
    argv: tuple
    expect: tuple
    category: str
    files: dict = field(default_factory=dict)
    stdin: str | None = None
    modes: dict = field(default_factory=dict)
    out_contains: str | None = None
    not_contains: str | None = None
    repeat: bool = False


def _set(d: dict, dotted: str, value):
    node = d
    keys = dotted.split(".")
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value


def scene(**changes) -> str:
    """The 20-frame reaching scene as JSON with ``changes`` (``arm__frames`` sets ``arm.frames``;
    the value ``DROP`` removes the key)."""
    d = reach_scene(20)
    for key, value in changes.items():
        if value is DROP:
            del d[key]
        else:
            _set(d, key.replace("__", "."), value)
    return json.dumps(d)


def lot(**changes) -> str:
    """The built-in parking lot as JSON with ``changes`` (as :func:`scene`)."""
    from tests.fuzz.harness import park_scene

    d = park_scene()
    for key, value in changes.items():
        _set(d, key.replace("__", "."), value)
    return json.dumps(d)


DROP = object()
REACH = ("reach", "--scene", "{scene}", "--timing", "fixed")
FT = ("food-trucks", "--data", "{data}")
GG = ("grid-game", "A")
OBS = ("reach", "--scene", "{scene}", "--timing", "fixed", "--observations", "{tmp}/obs.csv")
MJCF = ("reach", "--mjcf", "{reacher}", "--site", "fingertip", "--horizon", "30")
SWEEP_GG = ("sweep", "grid-game", "--workers", "0", "--out", "{tmp}/g.csv")

_far_targets = [[x + 5.0, y, z] for x, y, z in reach_scene(20)["targets"]]
_deep = "[" * 100_000 + "]" * 100_000
_stimuli_note = "{data}/exp1_stimuli.json"

CASES = [
    # --- the failures the issue names, with the outcome it demands --------------------------------
    Case(
        "particles-1e9",
        (*REACH, "--method", "importance", "--particles", "1000000000"),
        ("error", "--particles"),
        "named-failure",
    ),
    Case(
        "scene-frames-1e6",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "1000"),
        "named-failure",
        files={"s.json": scene(frames=1_000_000)},
    ),
    Case("grid-rounds-1e6", (*GG, "--rounds", "1000000"), ("error", "--rounds"), "named-failure"),
    Case("grid-beta-1e308", (*GG, "--beta", "1e308"), ("error", "--beta"), "named-failure"),
    Case(
        "targets-5m-away",
        ("reach", "--scene", "{tmp}/s.json", "--json"),
        ("error", "reach"),
        "named-failure",
        files={"s.json": scene(targets=_far_targets)},
    ),
    Case(
        "negative-table-height",
        ("reach", "--scene", "{tmp}/s.json", "--json"),
        ("error", "table_height"),
        "named-failure",
        files={"s.json": scene(table_height=-0.75)},
    ),
    Case(
        "plot-without-extension",
        (*REACH, "--plot", "{tmp}/fig"),
        ("ok", None),
        "named-failure",
        out_contains="{tmp}/fig.png",
    ),
    Case("plot-existing-directory", (*REACH, "--plot", "{tmp}"), ("error", "directory"), "named-failure"),
    Case(
        "scene-unreadable",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "s.json"),
        "named-failure",
        files={"s.json": scene()},
        modes={"s.json": 0},
    ),
    Case(
        "scene-deeply-nested",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "nested"),
        "named-failure",
        files={"s.json": _deep},
    ),
    Case(
        "scene-frames-1e400",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "frames"),
        "named-failure",
        files={"s.json": scene(frames=120).replace('"frames": 120', '"frames": 1e400')},
    ),
    Case(
        "csv-cell-200k",
        OBS,
        ("error", "obs.csv"),
        "named-failure",
        files={"obs.csv": "x,y,z\n" + "1" * 200_000 + ",0,0\n"},
    ),
    Case(
        "exp1-stimuli-truncated",
        (*FT, "--scenario", "1"),
        ("error", "exp1_stimuli.json"),
        "named-failure",
        files={_stimuli_note: "TRUNCATE:1000"},
    ),
    Case(
        "exp1-stimuli-wrong-type",
        (*FT, "--scenario", "1"),
        ("error", "exp1_stimuli.json"),
        "named-failure",
        files={_stimuli_note: "SET:world_sets=5"},
    ),
    Case(
        "food-trucks-plot-missing-dir",
        (*FT, "--scenario", "1", "--plot", "{tmp}/missing/f.png"),
        ("error", "does not exist"),
        "named-failure",
    ),
    Case(
        "nan-target",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "nan"),
        "named-failure",
        files={"s.json": scene().replace("0.2,", "NaN,", 1)},
    ),
    Case(
        "frames-as-text",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "'120'"),
        "named-failure",
        files={"s.json": scene(frames="120")},
    ),
    Case(
        "sites-as-string",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "sites"),
        "named-failure",
        files={"s.json": scene(sites="hand")},
        not_contains="'h', 'a'",
    ),
    Case(
        "exp2-stimuli-truncated",
        (*FT, "--experiment", "2", "--scenario", "4"),
        ("error", "exp2_stimuli.json"),
        "named-failure",
        files={"{data}/exp2_stimuli.json": "TRUNCATE:500"},
    ),
    # --- option checks ---------------------------------------------------------------------------
    Case("reach-target-off-grid", (*REACH, "--target", "4,0"), ("error", "target"), "option"),
    Case("reach-seed-negative", (*REACH, "--seed", "-1"), ("error", "--seed"), "option"),
    Case(
        "reach-particles-zero",
        (*REACH, "--method", "importance", "--particles", "0"),
        ("error", "particles"),
        "option",
    ),
    Case(
        "reach-particles-nan",
        (*REACH, "--method", "smc", "--particles", "nan"),
        ("error", "particles"),
        "option",
    ),
    Case(
        "reach-duration-negative",
        ("reach", "--scene", "{scene}", "--duration", "-1"),
        ("error", "duration"),
        "option",
    ),
    Case(
        "reach-duration-nan",
        ("reach", "--scene", "{scene}", "--duration", "nan"),
        ("error", "duration"),
        "option",
    ),
    Case(
        "reach-duration-1e308",
        ("reach", "--scene", "{scene}", "--duration", "1e308"),
        ("error", "duration"),
        "option",
    ),
    Case("reach-onset-huge", ("reach", "--scene", "{scene}", "--onset", "100"), ("error", "onset"), "option"),
    Case(
        "reach-continuous-enumerate",
        ("reach", "--scene", "{scene}", "--timing", "continuous"),
        ("error", "importance"),
        "option",
    ),
    Case(
        "reach-goals-continuous-no-stream", (*REACH, "--goals", "continuous"), ("error", "--stream"), "option"
    ),
    Case("reach-stream-lsl-no-pylsl", (*REACH, "--stream", "lsl:nothing"), ("error", "pylsl"), "option"),
    Case("reach-stream-and-json", (*REACH, "--stream", "-", "--json"), ("error", "--json"), "option"),
    Case("reach-frame-skip-without-mjcf", (*REACH, "--frame-skip", "2"), ("error", "--mjcf"), "option"),
    Case("park-spot-6", ("park", "--spot", "6"), ("error", "spot"), "option"),
    Case("food-trucks-beta-zero", (*FT, "--beta", "0"), ("error", "beta"), "option"),
    Case("food-trucks-beta-1e308", (*FT, "--beta", "1e308"), ("error", "beta"), "option"),
    Case("food-trucks-scenario-999", (*FT, "--scenario", "999"), ("error", "scenario"), "option"),
    Case("food-trucks-path-text", (*FT, "--layout", "1", "--path", "a,b"), ("error", "path"), "option"),
    Case("food-trucks-path-jump", (*FT, "--layout", "1", "--path", "2,2 5,5"), ("error", "path"), "option"),
    Case("food-trucks-layout-without-path", (*FT, "--layout", "1"), ("error", "path"), "option"),
    Case("grid-game-unknown", ("grid-game", "E"), ("error", "invalid choice"), "option"),
    Case("grid-rounds-zero", (*GG, "--rounds", "0"), ("error", "--rounds"), "option"),
    Case("grid-norm-bonus-inf", (*GG, "--norm-bonus", "inf"), ("error", "--norm-bonus"), "option"),
    Case(
        "grid-observe-with-rounds",
        (*GG, "--observe", "{match}", "--rounds", "5"),
        ("error", "--rounds"),
        "option",
    ),
    Case(
        "coordinate-replan-zero",
        ("coordinate-reach", "--replan-every", "0"),
        ("error", "--replan-every"),
        "option",
    ),
    Case(
        "manipulate-iterations-zero", ("manipulate", "--iterations", "0"), ("error", "iterations"), "option"
    ),
    Case(
        "manipulate-angle-off",
        ("manipulate", "--angle", "0.5", "--iterations", "1", "--samples", "1"),
        ("error", "angle"),
        "option",
    ),
    Case("manipulate-pose-with-twirl", ("manipulate", "--pose", "curl"), ("error", "--pose"), "option"),
    Case("sweep-seeds-backwards", (*SWEEP_GG, "--seeds", "5:2"), ("error", "seeds"), "option"),
    Case(
        "sweep-food-trucks-beta-nan",
        (
            "sweep",
            "food-trucks",
            "--workers",
            "0",
            "--experiment",
            "2",
            "--beta",
            "nan",
            "--data",
            "{data}",
            "--out",
            "{tmp}/f.csv",
        ),
        ("error", "beta"),
        "option",
    ),
    Case(
        "batch-workers-zero-with-scheduler",
        (
            "batch",
            "reach",
            "--observations",
            "{tmp}",
            "--out",
            "{tmp}/b.csv",
            "--workers",
            "0",
            "--scheduler",
            "tcp://127.0.0.1:9",
        ),
        ("error", "--scheduler"),
        "option",
        files={"a.csv": hand_csv(5)},
    ),
    Case("no-command", (), ("error", "command"), "option"),
    Case("unknown-command", ("frobnicate",), ("error", "invalid choice"), "option"),
    # --- file formats ----------------------------------------------------------------------------
    Case(
        "scene-not-utf8",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "s.json"),
        "file",
        files={"s.json": b"\xff\xfe\x00\x81" * 50},
    ),
    Case(
        "scene-missing-targets",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "targets"),
        "file",
        files={"s.json": scene(targets=DROP)},
    ),
    Case(
        "scene-unknown-key",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "colour"),
        "file",
        files={"s.json": scene(colour="red")},
    ),
    Case(
        "scene-observation-noise-zero",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "observation_noise"),
        "file",
        files={"s.json": scene(observation_noise=0)},
    ),
    Case(
        "scene-arm-length-negative",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "upper_arm_length"),
        "file",
        files={"s.json": scene(arm__upper_arm_length=-0.3)},
    ),
    Case(
        "scene-start-pose-short",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "start_pose"),
        "file",
        files={"s.json": scene(start_pose=[0.1, 0.2, 0.3])},
    ),
    Case(
        "park-scene-one-spot",
        ("park", "--scene", "{tmp}/p.json"),
        ("error", "spots"),
        "file",
        files={"p.json": lot(spots=[[3.0, 6.0, 1.57]])},
    ),
    Case("observations-wrong-header", OBS, ("error", "obs.csv"), "file", files={"obs.csv": "a,b,c\n1,2,3\n"}),
    Case(
        "observations-text-cell", OBS, ("error", "obs.csv"), "file", files={"obs.csv": "x,y,z\n0.1,abc,0.8\n"}
    ),
    Case(
        "observations-far-away",
        OBS,
        ("error", ("obs.csv", "--observations")),
        "file",
        files={"obs.csv": "x,y,z\n100,0,0.8\n"},
    ),
    Case(
        "observations-all-lost",
        (*OBS, "--json"),
        ("error", ("obs.csv", "--observations")),
        "file",
        files={"obs.csv": "x,y,z\n" + "nan,nan,nan\n" * 5},
    ),
    Case(
        "observations-bom-crlf",
        (*OBS, "--json"),
        ("ok", None),
        "file",
        files={"obs.csv": ("\ufeff" + hand_csv(6)).replace("\n", "\r\n")},
    ),
    Case(
        "match-truncated",
        (*GG, "--observe", "{tmp}/m.json"),
        ("error", "m.json"),
        "file",
        files={"m.json": "MATCH-TRUNCATE:60"},
    ),
    Case(
        "match-bad-move",
        (*GG, "--observe", "{tmp}/m.json"),
        ("error", "move"),
        "file",
        files={"m.json": json.dumps({"rounds": 1, "moves": [[["X", "N"]]]})},
    ),
    Case(
        "mjcf-targets-far",
        (*MJCF, "--targets", "{tmp}/t.csv"),
        ("error", "reach"),
        "file",
        files={"t.csv": "x,y,z\n5,0,0.01\n0,5,0.01\n"},
    ),
    Case(
        "mjcf-start-unknown-joint",
        (*MJCF, "--targets", "{targets}", "--start", "{tmp}/st.csv"),
        ("error", "nojoint"),
        "file",
        files={"st.csv": "nojoint\n0.5\n"},
    ),
    Case(
        "mjcf-not-xml",
        ("reach", "--mjcf", "{tmp}/bad.xml", "--site", "tip", "--targets", "{targets}"),
        ("error", "bad.xml"),
        "file",
        files={"bad.xml": "<mujoco><worldbody>"},
    ),
    Case(
        "people-missing-column",
        (*FT, "--experiment", "2", "--compare-people", "--people", "{tmp}/pp.csv", "--boot", "5"),
        ("error", "pp.csv"),
        "file",
        files={"pp.csv": "experiment,scenario,quantity,option,subject\n2,1,world,1,a\n"},
    ),
    Case(
        "data-folder-empty",
        ("food-trucks", "--data", "{tmp}/empty", "--scenario", "1"),
        ("error", "exp1_stimuli.json"),
        "file",
        files={"empty/": ""},
    ),
    Case(
        "exp1-percepts-truncated",
        (*FT, "--scenario", "1"),
        ("error", "exp1_percepts.json"),
        "file",
        files={"{data}/exp1_percepts.json": "TRUNCATE:300"},
    ),
    Case(
        "stream-wrong-header",
        ("reach", "--scene", "{scene}", "--timing", "fixed", "--stream", "-"),
        ("error", "x,y,z"),
        "file",
        stdin="a,b,c\n1,2,3\n",
    ),
    # --- output paths ----------------------------------------------------------------------------
    Case("plot-empty-name", (*REACH, "--plot", ""), ("error", "file name"), "path"),
    Case("plot-txt", (*REACH, "--plot", "{tmp}/f.txt"), ("error", ".txt"), "path"),
    Case(
        "batch-out-directory",
        ("batch", "reach", "--observations", "{tmp}", "--out", "{tmp}"),
        ("error", "directory"),
        "path",
    ),
    Case(
        "sweep-out-missing-folder",
        (*SWEEP_GG[:4], "--out", "{tmp}/nowhere/g.csv", "--seeds", "0:1"),
        ("error", "does not exist"),
        "path",
    ),
    Case(
        "grid-plot-no-extension",
        (*GG, "--rounds", "2", "--plot", "{tmp}/g"),
        ("ok", None),
        "path",
        out_contains="{tmp}/g.png",
    ),
    Case(
        "sweep-out-no-extension",
        (*SWEEP_GG[:4], "--out", "{tmp}/rows", "--seeds", "0:2", "--rounds", "2", "--json"),
        ("ok", None),
        "path",
        out_contains="rows.csv",
    ),
    # --- resource bounds -------------------------------------------------------------------------
    Case(
        "smc-particles-1e7",
        (*REACH, "--method", "smc", "--particles", "10000000"),
        ("error", "--particles"),
        "resource",
    ),
    Case(
        "park-frames-1e6",
        ("park", "--scene", "{tmp}/p.json"),
        ("error", "1000"),
        "resource",
        files={"p.json": lot(frames=1_000_000)},
    ),
    Case(
        "manipulate-iterations-1e9",
        ("manipulate", "--iterations", "1000000000"),
        ("error", "--iterations"),
        "resource",
    ),
    Case(
        "manipulate-samples-1e9",
        ("manipulate", "--iterations", "1", "--samples", "1000000000"),
        ("error", "--samples"),
        "resource",
    ),
    Case(
        "food-trucks-boot-1e9",
        (*FT, "--experiment", "2", "--compare-people", "--people", "{people}", "--boot", "1000000000"),
        ("error", "--boot"),
        "resource",
    ),
    Case("sweep-seeds-1e9", (*SWEEP_GG, "--seeds", "0:1000000000"), ("error", "seeds"), "resource"),
    Case(
        "sweep-items-times-rounds",
        (*SWEEP_GG, "--seeds", "0:100000", "--rounds", "10000"),
        ("error", "at most"),
        "resource",
    ),
    Case(
        "sweep-beta-range-1e9",
        (
            "sweep",
            "food-trucks",
            "--workers",
            "0",
            "--experiment",
            "2",
            "--beta",
            "0:1e9:1e-9",
            "--data",
            "{data}",
            "--out",
            "{tmp}/f.csv",
        ),
        ("error", "beta"),
        "resource",
    ),
    Case(
        "observations-100k-rows",
        OBS,
        ("error", "2.5"),
        "resource",
        files={"obs.csv": "x,y,z\n" + "0.2,0.1,0.8\n" * 100_000},
    ),
    Case(
        "scene-100k-targets",
        ("reach", "--scene", "{tmp}/s.json"),
        ("error", "targets"),
        "resource",
        files={"s.json": scene(targets=[[0.3, 0.0, 0.78]] * 100_000)},
    ),
    # --- determinism (held) ----------------------------------------------------------------------
    Case("reach-deterministic", (*REACH, "--seed", "3", "--json"), ("ok", None), "determinism", repeat=True),
    Case(
        "grid-game-deterministic",
        ("grid-game", "C", "--rounds", "3", "--seed", "5", "--json"),
        ("ok", None),
        "determinism",
        repeat=True,
    ),
    Case(
        "food-trucks-deterministic",
        (*FT, "--scenario", "1", "--json"),
        ("ok", None),
        "determinism",
        repeat=True,
    ),
    Case(
        "batch-park-bad-recording-is-a-row",
        (
            "batch",
            "park",
            "--workers",
            "0",
            "--scene",
            "{lot}",
            "--timing",
            "fixed",
            "--observations",
            "{tmp}/drives",
            "--out",
            "{tmp}/b.csv",
            "--json",
        ),
        ("ok", None),
        "determinism",
        files={"drives/a.csv": car_csv(5), "drives/b.csv": "centre_x\nabc\n"},
    ),
]
"""The regression cases (93)."""
