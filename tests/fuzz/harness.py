"""Run ``ppl-ige`` in this process as a user's shell would, and check issue 16's contract.

The contract (``ppl_ige.models.cli``): ``main(argv)`` returns 0 (success; with ``--json`` stdout is
exactly one JSON object) or 2 (bad input: exactly one line on stderr, starting ``error: ``, no
traceback). An exception escaping ``main``, any other status, or a run longer than
:func:`time_bound` is a failure.

Each run is bounded: the failure criterion is the run's CPU time (this process's user and system
time, which another job on the machine does not inflate as it inflates wall time) against
:func:`time_bound`; two hard limits stop a run (:class:`Runaway`, a ``BaseException`` so no
``except Exception`` below swallows it): CPU time at :data:`HARD_LIMIT_FACTOR` x the bound
(``ITIMER_PROF``: unbounded work) and wall time at :data:`WALL_LIMIT_FACTOR` x the bound
(``ITIMER_REAL``: a run that waits without working, on a pipe with no writer say, still fails,
however loaded the machine); and an address-space limit (``RLIMIT_AS`` lowered for the run to
this process's size plus :data:`MEMORY_HEADROOM`), so an input that asks for unbounded work fails
its test instead of hanging or exhausting the machine.
Warnings are shown on the captured stderr as a fresh process would show them.

Time bound measured on this machine (2 shared cores, in-process, torch at one thread), typical
valid inputs, warm: reach, 20-frame scene 3.5-3.8 s (7.4 s cold, the first run of the session);
park, the 90-frame built-in lot 7.3 s (20 frames 7.6 s); food-trucks one scenario 2.3 s, all 78
scenarios 4.0 s, a path of one's own 2.5 s, --compare-people on Experiment 2 with 3 subjects and
--boot 10 10.6 s;
manipulate --iterations 1 --samples 1 1.3 s (--hand adroit --horizon 5-8, with its iLQG reference
and demonstration, 12.7-13.3 s beside another job); coordinate-reach 2.6 s; grid-game 2 rounds 0.03 s;
sweep grid-game 2 items 0.05 s; refusals by the parser or a file check under 0.05 s. Bases below
are about 3x the slowest typical run of each command (cold start and a busy machine included).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import signal
import sys
import time
import traceback
import warnings
from dataclasses import dataclass
from pathlib import Path

BASE_SECONDS = {
    "reach": 25.0,
    "park": 30.0,
    "food-trucks": 35.0,
    "coordinate-reach": 15.0,
    "manipulate": 40.0,
    "grid-game": 5.0,
    "batch": 30.0,
    "sweep": 35.0,
    "data": 10.0,
}
"""Seconds any run of a command may take before its input's size counts (see the module doc)."""

DEFAULT_BASE_SECONDS = 10.0
"""The base of a command not in :data:`BASE_SECONDS` (``ppl-ige`` alone, an unknown command)."""

PER_BYTE_SECONDS = 2e-6
"""Seconds per byte of input (argv text, files, stdin): 2 s a megabyte, about 20x what reading and
checking a JSON or CSV file costs here; work must grow no faster than the input."""

HARD_LIMIT_FACTOR = 3.0
"""The run is stopped (:class:`Runaway`) when its CPU time reaches this multiple of its bound: the
bound is still the failure criterion, the hard limit only keeps the suite from hanging."""

WALL_LIMIT_FACTOR = 10.0
"""The run is stopped (:class:`Runaway`) when its wall time reaches this multiple of its bound: a
run that blocks (no CPU time) is a hang however loaded the machine is; a working run on a machine
shared by several jobs (wall time 3-5x its CPU time was seen on 2 cores) stays under it."""

MEMORY_HEADROOM = 4 << 30
"""Bytes of address space a run may add to this process (4 GiB; the largest valid run of the
suite adds about 0.4 GiB)."""


CI_EXAMPLES = 8
"""The ``ci`` profile's max_examples (tests/fuzz/conftest.py): per-test budgets scale with it."""


def examples(n: int) -> int:
    """``n`` examples under the ``ci`` profile, proportionally more under ``long`` (``PPL_IGE_FUZZ``)."""
    from hypothesis import settings

    return max(1, round(n * settings.default.max_examples / CI_EXAMPLES))


class Runaway(BaseException):
    """A run went past its hard time limit."""


@dataclass
class Result:
    """One run: ``status`` (None when an exception escaped ``main``), captured ``out`` and ``err``,
    wall ``seconds``, the escaped exception's ``traceback`` text (or None), the ``bound`` in seconds
    the run's CPU time had to keep, the ``argv`` and the run's ``cpu_seconds``."""

    status: int | None
    out: str
    err: str
    seconds: float
    traceback: str | None
    bound: float
    argv: list
    cpu_seconds: float = 0.0

    def describe(self) -> str:
        tail = (self.traceback or "").strip().splitlines()[-1:] or [""]
        return (
            f"argv={self.argv!r} status={self.status!r} cpu {self.cpu_seconds:.2f} s, "
            f"wall {self.seconds:.2f} s (bound {self.bound:.1f} s of CPU)"
            f"\nstderr={self.err[-1500:]!r}\nstdout={self.out[:500]!r}\nexception={tail[0]!r}"
        )


def input_size(argv, files=(), stdin: str | None = None) -> int:
    """Bytes of input: the argv text, the named files (or folders, their files), stdin."""
    size = sum(len(str(a).encode("utf-8", "replace")) for a in argv) + len((stdin or "").encode())
    for f in files:
        p = Path(f)
        try:
            size += (
                sum(q.stat().st_size for q in p.rglob("*") if q.is_file()) if p.is_dir() else p.stat().st_size
            )
        except OSError:
            pass
    return size


def time_bound(argv, size: int) -> float:
    """Seconds a run of ``argv`` with ``size`` bytes of input may take: base + per byte x size."""
    command = next((a for a in argv if not str(a).startswith("-")), "")
    return BASE_SECONDS.get(command, DEFAULT_BASE_SECONDS) + PER_BYTE_SECONDS * size


def _show_warning(message, category, filename, lineno, file=None, line=None):
    sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


@contextlib.contextmanager
def _bounded(cpu_seconds: float, wall_seconds: float):
    def stop_working(signum, frame):
        raise Runaway(f"still working after {cpu_seconds:.0f} s of CPU time")

    def stop_waiting(signum, frame):
        raise Runaway(f"still running after {wall_seconds:.0f} s of wall time (waiting, or the machine is "
                      "far busier than the bound allows)")

    previous = signal.signal(signal.SIGALRM, stop_waiting), signal.signal(signal.SIGPROF, stop_working)
    signal.setitimer(signal.ITIMER_REAL, wall_seconds)
    signal.setitimer(signal.ITIMER_PROF, cpu_seconds)
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    try:
        with open("/proc/self/statm") as fh:
            vm = int(fh.read().split()[0]) * resource.getpagesize()
        limit = vm + MEMORY_HEADROOM
        if hard == resource.RLIM_INFINITY or limit < hard:
            resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (OSError, ValueError):
        pass
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGALRM, previous[0])
        signal.signal(signal.SIGPROF, previous[1])
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


_SCRATCH: list = []


def scratch_dir() -> str:
    """A temporary folder, the working directory of every run (removed at exit): a relative path
    in a run's ``argv`` is relative to it."""
    if not _SCRATCH:
        import atexit
        import shutil
        import tempfile

        _SCRATCH.append(tempfile.mkdtemp(prefix="ppl_ige_fuzz_cwd_"))
        atexit.register(shutil.rmtree, _SCRATCH[0], ignore_errors=True)
    return _SCRATCH[0]


def run(argv, *, files=(), stdin: str | None = None, hard_factor: float = HARD_LIMIT_FACTOR,
        wall_factor: float = WALL_LIMIT_FACTOR) -> Result:
    """Run ``main(argv)`` in this process, stdout/stderr captured, stdin from ``stdin`` (text), in a
    scratch working directory (relative paths in ``argv`` resolve there).

    :param files: the input files (or folders) of the run, counted in its size for the time bound.
    :param hard_factor: the run is stopped when its CPU time reaches this multiple of its bound.
    :param wall_factor: the run is stopped when its wall time reaches this multiple of its bound.
    """
    from ppl_ige.models.cli import main

    argv = [str(a) for a in argv]
    bound = time_bound(argv, input_size(argv, files, stdin))
    out, err = io.StringIO(), io.StringIO()
    status, tb = None, None
    old_stdin, old_cwd = sys.stdin, os.getcwd()
    sys.stdin = io.StringIO(stdin or "")
    os.chdir(scratch_dir())  # a relative path drawn as a value (--out abc) must not land in the repository
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.filterwarnings("ignore", category=DeprecationWarning)
            warnings.showwarning = _show_warning
            with _bounded(bound * hard_factor, bound * wall_factor):
                try:
                    status = main(argv)
                except SystemExit as e:
                    status = e.code if isinstance(e.code, int) or e.code is None else 1
                    if e.code is not None and not isinstance(e.code, int):
                        err.write(f"{e.code}\n")
    except (Exception, Runaway, MemoryError, RecursionError) as e:  # the contract's failures
        tb = "".join(traceback.format_exception(type(e), e, e.__traceback__))
    finally:
        sys.stdin = old_stdin
        os.chdir(old_cwd)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    result = Result(status, out.getvalue(), err.getvalue(), seconds, tb, bound, argv, cpu)
    _record(result)
    return result


def outcome(result: Result) -> str:
    """``"error"`` (exit 2, one ``error:`` line), ``"ok"`` (exit 0) or ``"failure"`` (anything else:
    an exception, another status, more lines, over the time bound): how the run counts in
    benchmarks/RESULTS.md."""
    if result.traceback is not None or result.cpu_seconds > result.bound or "Traceback" in result.err:
        return "failure"
    if result.status == 0:
        return "ok"
    lines = error_lines(result)
    if result.status == 2 and len(lines) == 1 and lines[0].startswith("error: "):
        return "error"
    return "failure"


def _record(result: Result) -> None:
    """Append the run's outcome to the JSON-lines file ``PPL_IGE_FUZZ_STATS`` names, if set
    (``benchmarks/bench_bad_input.py`` counts them)."""
    path = os.environ.get("PPL_IGE_FUZZ_STATS")
    if not path:
        return
    row = {"test": os.environ.get("PYTEST_CURRENT_TEST", "").split(" ")[0], "command": result.argv[:1],
           "outcome": outcome(result), "status": result.status, "seconds": round(result.seconds, 3),
           "cpu_seconds": round(result.cpu_seconds, 3)}
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps(row) + "\n")


def error_lines(result: Result) -> list[str]:
    """The lines of the run's stderr (split at newlines only: not ``splitlines()``' \\x1c-\\x1e,
    \\x85), less a stream's ``ready:`` protocol line, which says the plans are ready before the
    frames are read."""
    lines = result.err.strip("\n").split("\n") if result.err.strip("\n") else []
    if any(a == "--stream" or a.startswith("--stream=") for a in result.argv):
        lines = [line for line in lines if not line.startswith("ready: ")]
    return lines


def assert_contract(result: Result, json_output: bool) -> None:
    """Issue 16's contract: exit 0 with valid output (with ``--json`` one JSON object, nothing else
    on stdout), or exit 2 with exactly one line on stderr starting ``error: `` (besides a stream's
    ``ready:`` line, which comes before the frames are read; at most 1,000
    characters more than the command line: it may quote the input's options, not a file's content)
    and no traceback; never an exception, another status, or longer than the run's time bound."""
    why = result.describe()
    assert result.traceback is None, f"an exception escaped main():\n{result.traceback}\n{why}"
    assert result.status in (0, 2), f"exit status {result.status!r}, not 0 or 2\n{why}"
    cpu = result.cpu_seconds
    assert cpu <= result.bound, f"worked {cpu:.1f} s of CPU, over its bound\n{why}"
    assert "Traceback" not in result.err, f"a traceback on stderr\n{why}"
    if result.status == 2:
        lines = error_lines(result)
        assert len(lines) == 1, f"exit 2 needs exactly one line on stderr, got {len(lines)}\n{why}"
        assert lines[0].startswith("error: "), f"the line must start 'error: '\n{why}"
        # One line, and a short one: it may quote the command line, not dump a file's contents.
        limit = 1000 + sum(len(a) for a in result.argv)
        assert len(lines[0]) <= limit, f"the error line is {len(lines[0])} characters (> {limit})\n{why}"
        # The last-resort MemoryError message means the run hit this harness's address-space cap
        # (MEMORY_HEADROOM): on a user's machine it would have been killed, not refused.
        assert "not enough memory for this input" not in lines[0], f"unbounded allocation, not refused\n{why}"
    elif json_output:
        obj = parse_json_object(result.out)
        assert obj is not None, f"--json must print exactly one JSON object on stdout\n{why}"
    else:
        assert result.out.strip() or result.err.strip(), f"exit 0 with no output at all\n{why}"


def parse_json_object(text: str):
    """The one JSON object ``text`` holds (strict: no NaN or Infinity), or None."""

    def refuse(constant):
        raise ValueError(constant)

    try:
        obj = json.loads(text, parse_constant=refuse)
    except ValueError:
        return None
    return obj if isinstance(obj, dict) else None


# Valid inputs, small so that a valid run is cheap ------------------------------------------------

_SHARED_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
BTOM_DATA = Path(os.environ.get("PPL_IGE_BTOM_REFERENCE") or _SHARED_DATA / "btom")
"""The converted BToM data, ``$PPL_IGE_BTOM_REFERENCE`` (tests/conftest.py) or ``../shared/data/btom``
beside the repository (read only: tests copy it into a temporary folder first)."""
BTOM_RELEASE = Path(os.environ.get("PPL_IGE_BTOM_RELEASE") or _SHARED_DATA / "btom-release")
"""The authors' BToM release (``data fetch --from``)."""


def reach_scene(frames: int = 20) -> dict:
    """The built-in reaching scene with ``frames`` frames (20: the cheapest to plan, 3.5 s)."""
    from ppl_ige.models.reaching.scene import ReachingScene

    d = ReachingScene.default().to_dict()
    d["frames"] = frames
    return d


def park_scene(frames: int = 90) -> dict:
    """The built-in parking lot with ``frames`` frames (90, its own: shorter lots stop short of spots)."""
    from ppl_ige.models.parking.scene import ParkingScene

    d = ParkingScene.default().to_dict()
    d["frames"] = frames
    return d


def hand_csv(rows: int = 10) -> str:
    """An observed reach: header x,y,z and ``rows`` frames moving from the hand's start toward
    target 5 (metres, the scene's frame)."""
    import numpy as np

    start, end = np.array([0.05, 0.1, 0.85]), np.array([0.27, 0.045, 0.78])
    lines = ["x,y,z"] + [
        ",".join(f"{v:.5f}" for v in start + (end - start) * t / max(rows - 1, 1)) for t in range(rows)
    ]
    return "\n".join(lines) + "\n"


def car_csv(rows: int = 6) -> str:
    """An observed drive: the car's centre and front, ``rows`` frames down the aisle."""
    lines = ["centre_x,centre_y,centre_z,front_x,front_y,front_z"]
    lines += [f"{-6 + 0.3 * t:.3f},0,0.5,{-4.6 + 0.3 * t:.3f},0,0.5" for t in range(rows)]
    return "\n".join(lines) + "\n"


def people_csv(experiment: int = 2, subjects: int = 3) -> str:
    """People's judgments in the long CSV format: Experiment 2 (19 scenarios x 6 options) or 1."""
    from ppl_ige.models.btom.data.judgments import CSV_COLUMNS, OPTION_NAMES

    n_scenarios = 19 if experiment == 2 else 78
    rows = [",".join(CSV_COLUMNS)]
    for quantity, options in OPTION_NAMES[experiment].items():
        for s in range(1, n_scenarios + 1):
            for k in range(1, len(options) + 1):
                for i in range(subjects):
                    rating = (s * 7 + k * 3 + i * 5) % (11 if experiment == 2 else 7) + (
                        0 if experiment == 2 else 1
                    )
                    rows.append(f"{experiment},{s},{quantity},{k},s{i},{rating}")
    return "\n".join(rows) + "\n"


def recorded_match(rounds: int = 2) -> str:
    """The JSON ``grid-game A --rounds N --json`` prints (a recorded match for ``--observe``)."""
    result = run(["grid-game", "A", "--rounds", str(rounds), "--json"])
    assert result.status == 0, result.describe()
    return result.out


def copy_btom_data(dest: Path) -> Path:
    """A writable copy of the BToM data in ``dest`` (with people's Experiment 2 judgments as
    ``exp2_people.csv``)."""
    import shutil

    import pytest

    if not (BTOM_DATA / "exp1_stimuli.json").is_file():
        pytest.skip(f"no BToM data at {BTOM_DATA} (set PPL_IGE_BTOM_REFERENCE)")
    shutil.copytree(BTOM_DATA, dest, dirs_exist_ok=True)
    for path in [dest, *dest.rglob("*")]:
        path.chmod(path.stat().st_mode | 0o200)  # the shared copy is read-only
    (dest / "exp2_people.csv").write_text(people_csv(2))
    return dest
