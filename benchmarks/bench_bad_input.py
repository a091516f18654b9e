"""How the commands answer bad input: the counts of benchmarks/RESULTS.md, "Bad input" (issue 16).

Runs the regression table (``tests/models/test_bad_input_regressions.py``: the 93 inputs of the
issue, each with the outcome it demands) and the fuzz suite (``tests/fuzz``: hypothesis over every
command's options and every file format) under pytest, with the harness recording every run's
outcome (``PPL_IGE_FUZZ_STATS``), and counts:

- inputs tried (runs of ``ppl-ige``);
- clean errors (exit 2, one ``error:`` line), handled (exit 0 with valid output);
- failures: runs that broke the contract (an exception, another exit status, more lines, over
  the time bound), and regression cases whose outcome is not the one demanded (a clean error
  where the issue wants a result, or the other way round).

    python benchmarks/bench_bad_input.py                       # the CI profile (8 examples a property)
    python benchmarks/bench_bad_input.py --profile long        # 400 examples a property, shrinking
    python benchmarks/bench_bad_input.py --examples 40         # the CI profile with 40 examples a property
    python benchmarks/bench_bad_input.py --suite round-two     # only issue 30's classes
    python benchmarks/bench_bad_input.py --repeats 3           # 3 runs: the durations' median and range

With ``--repeats N`` the suites run N times, each run followed by its baseline (pytest collecting the
same tests, none run); the durations (wall, and CPU of pytest and its children) are given as median
(min-max), and the counts, the first run's, are checked to agree in every run. The durations say
how long a run took; no timing claim rests on them.

The third table counts issue 30's classes one by one (``tests/fuzz/test_fuzz_round_two*.py``): each
class's runs through the harness and whether its test passed (the Ctrl-C test runs ``ppl-ige`` as a
subprocess, and a few call ``main`` directly: they count as tests, not harness runs).

Writes ``benchmarks/results_bad_input.md`` (the table) unless ``--out ''``.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_pytest(
    targets: list[str], profile: str, stats: Path, examples: int | None = None
) -> tuple[int, dict]:
    """Run pytest on ``targets`` with the fuzz ``profile``; the harness appends to ``stats``.

    :returns: (pytest's exit status, {"passed": n, "failed": n, "skipped": n} from its JUnit report).
    """
    import xml.etree.ElementTree as ET

    report = stats.with_suffix(".xml")
    env = {**os.environ, "PPL_IGE_FUZZ": profile, "PPL_IGE_FUZZ_STATS": str(stats)}
    if examples:
        env["PPL_IGE_FUZZ_EXAMPLES"] = str(examples)
    env.setdefault("MUJOCO_GL", "osmesa")
    status = subprocess.call(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={report}", *targets],
        cwd=ROOT,
        env=env,
    )
    suite = ET.parse(report).getroot()
    suite = suite.find("testsuite") if suite.tag == "testsuites" else suite
    counts = {k: int(suite.get(k, 0)) for k in ("tests", "failures", "errors", "skipped")}
    cases = {}
    for case in suite.iter("testcase"):
        name = case.get("name", "").split("[")[0]
        failed = case.find("failure") is not None or case.find("error") is not None
        if case.get("classname", "").split(".")[-1].startswith("test_fuzz_round_two"):
            cases.setdefault(name, []).append(not failed)
    return status, {
        "tests": counts["tests"],
        "failed": counts["failures"] + counts["errors"],
        "skipped": counts["skipped"],
        "round_two": cases,
    }


def tally(stats: Path) -> dict:
    """Runs by outcome, overall and by command, from the harness's JSON lines."""
    rows = [json.loads(line) for line in stats.read_text().splitlines() if line.strip()]
    by = collections.defaultdict(collections.Counter)
    by_test = collections.defaultdict(collections.Counter)
    for r in rows:
        if "test_fuzz_round_two" in r["test"]:
            by_test[r["test"].split("::")[-1].split("[")[0]][r["outcome"]] += 1
    from ppl_ige.models.cli import _commands, build_parser

    known = set(_commands(build_parser()))
    for r in rows:
        command = r["command"][0] if r["command"] else "(no arguments)"
        command = command if command in known or command == "(no arguments)" else "(not a command)"
        by[command][r["outcome"]] += 1
        by["all"][r["outcome"]] += 1
    return {"rows": len(rows), "by": by, "by_test": by_test, "seconds": sum(r["seconds"] for r in rows)}


def round_two_table(results: dict) -> list[str]:
    """The table of issue 30's classes: harness runs by outcome and the test's result, per class."""
    runs = collections.defaultdict(collections.Counter)
    passed = {}
    for r in results.values():
        for test, c in r["by_test"].items():
            runs[test].update(c)
        for test, ok in r["pytest"]["round_two"].items():
            passed.setdefault(test, []).extend(ok)
    if not passed:
        return []
    lines = ["", "Issue 30's classes (`tests/fuzz/test_fuzz_round_two*.py`; a class without harness runs "
             "checks its own way: a subprocess, or `main` called directly):", "",
             "| class | tried | clean errors | handled | failures | test |", "|---|---|---|---|---|---|"]
    for test in sorted(passed):
        c = runs.get(test, collections.Counter())
        ok = passed[test]
        verdict = "passed" if all(ok) else f"**failed** {ok.count(False)} of {len(ok)}"
        name = test.removeprefix("test_").replace("_", " ")
        counts = f"{sum(c.values())} | {c['error']} | {c['ok']} | {c['failure']}"
        lines.append(f"| {name} | {counts} | {verdict} |")
    return lines


def children_cpu() -> float:
    """User + system seconds of this process's finished children."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def one_run(suites, args) -> dict:
    """Every suite once, then its baseline (pytest collecting the same tests, none run):
    ``{"results", "wall", "time": {suite: (wall, CPU)}, "baseline": {suite: (wall, CPU)}}``."""
    out = {"results": {}, "time": {}, "baseline": {}}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        for name, targets in suites:
            stats = Path(tmp) / f"{name}.jsonl"
            stats.touch()
            w, c = time.perf_counter(), children_cpu()
            status, tests = run_pytest(targets, args.profile, stats, args.examples)
            out["time"][name] = (time.perf_counter() - w, children_cpu() - c)
            out["results"][name] = {"pytest": tests, "status": status, **tally(stats)}
        out["wall"] = time.perf_counter() - t0
    for name, targets in suites:
        w, c = time.perf_counter(), children_cpu()
        subprocess.call([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--collect-only",
                         *targets], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out["baseline"][name] = (time.perf_counter() - w, children_cpu() - c)
    return out


def timing_lines(runs, load0) -> list[str]:
    """The suites' durations over the repeats, median (min-max), beside the baseline of each repeat."""
    def spread(v):
        return f"{statistics.median(v):.0f} ({min(v):.0f}-{max(v):.0f})"

    def counts(run):
        return {k: (dict(r["by"]["all"]), r["rows"], r["pytest"]["failed"], r["pytest"]["tests"])
                for k, r in run["results"].items()}

    same = all(counts(r) == counts(runs[0]) for r in runs[1:])
    lines = [f"{len(runs)} repeats (load average {load0} at the start, {load()} at the end); the counts "
             f"below are the first repeat's, {'identical in all' if same else 'DIFFERENT between the'} "
             f"{len(runs)}. Durations, median (min-max) over the repeats, in seconds (CPU: pytest's "
             "process and its children); baseline of each repeat: pytest collecting the same tests "
             "(imports, none run):",
             "", "| suite | wall | CPU | baseline wall | baseline CPU |", "|---|---|---|---|---|"]
    for name in runs[0]["time"]:
        (w, c), (bw, bc) = (list(zip(*(r[k][name] for r in runs))) for k in ("time", "baseline"))
        lines.append(f"| {name} | {spread(w)} | {spread(c)} | {spread(bw)} | {spread(bc)} |")
    if not same:
        lines += ["", "Counts by repeat: " + "; ".join(str(counts(r)) for r in runs)]
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--profile", default="ci", choices=("ci", "long"), help="the fuzz suite's hypothesis profile"
    )
    ap.add_argument(
        "--out",
        default=str(ROOT / "benchmarks" / "results_bad_input.md"),
        help="the table's file ('' for none)",
    )
    ap.add_argument(
        "--examples", type=int, default=None, help="examples a fuzz property (default: the profile's)"
    )
    ap.add_argument("--suite", default="all", choices=("all", "round-two"),
                    help="all (the regressions and the whole fuzz suite) or only issue 30's classes")
    ap.add_argument("--repeats", type=int, default=1,
                    help="runs of the suites (the durations' median and range; the counts must agree)")
    args = ap.parse_args()
    suites = (
        (("regressions", ["tests/models/test_bad_input_regressions.py"]), ("fuzz", ["tests/fuzz"]))
        if args.suite == "all" else
        (("round two", ["tests/fuzz/test_fuzz_round_two.py", "tests/fuzz/test_fuzz_round_two_outputs.py"]),)
    )
    load0 = load()
    runs = [one_run(suites, args) for _ in range(args.repeats)]
    results, wall = runs[0]["results"], runs[0]["wall"]
    examples = f", {args.examples} examples a property" if args.examples else ""
    lines = [
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; profile `{args.profile}`{examples}; "
        f"wall {wall:.0f} s{' (the first run)' if args.repeats > 1 else ''}.",
        "",
    ]
    if args.repeats > 1:
        lines += timing_lines(runs, load0) + [""]
    lines += [
        "| suite | inputs tried | clean errors (exit 2, one line) | handled (exit 0) | contract failures "
        "| tests failed / run |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        c = r["by"]["all"]
        lines.append(
            f"| {name} | {r['rows']} | {c['error']} | {c['ok']} | {c['failure']} | "
            f"{r['pytest']['failed']} / {r['pytest']['tests'] - r['pytest']['skipped']} |"
        )
    lines += [
        "",
        "By command (both suites):",
        "",
        "| command | tried | clean errors | handled | failures |",
        "|---|---|---|---|---|",
    ]
    merged = collections.defaultdict(collections.Counter)
    for r in results.values():
        for command, c in r["by"].items():
            merged[command].update(c)
    for command in sorted(merged, key=lambda k: (k == "all", k)):
        c = merged[command]
        lines.append(f"| {command} | {sum(c.values())} | {c['error']} | {c['ok']} | {c['failure']} |")
    lines += round_two_table(results)
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        command = "python benchmarks/bench_bad_input.py --profile " + args.profile
        command += f" --examples {args.examples}" if args.examples else ""
        command += f" --suite {args.suite}" if args.suite != "all" else ""
        command += f" --repeats {args.repeats}" if args.repeats > 1 else ""
        Path(args.out).write_text(f"# Bad input — `{command}`\n\n" + text)
    return 0 if all(r["status"] == 0 for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
