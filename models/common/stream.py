"""``--stream`` of the goal commands (``reach``, ``park``): the goal posterior at sensor speed.

The plans are made first; then one line on stderr says the command is ready, and frames are
read as they arrive, from standard input (``-``: a CSV header, then one row per frame, read
line by line) or from a Lab Streaming Layer stream (``lsl:NAME``, through the optional
``pylsl``). For each frame one JSON line goes to stdout, flushed at once::

    {"frame": t, "posterior": [K floats], "map": k, "p_map": p, "seconds": s}

With continuous goals (``reach --stream --goals continuous --method smc``: a target anywhere
on the table, :class:`~ppl_ige.goals.atlas_filter.ContinuousGoalSMC` over the scene's plan
atlas) ``"posterior"`` is the particles' summary ``{"mean": [x, y], "covariance": [[..], [..]],
"ess": e}`` and ``"map"`` the posterior mean ``[x, y]`` (metres on the table), ``"p_map"`` null.

``seconds`` is the wall time spent on the frame once its row is read (updating the posterior
and writing its line, less the write itself).
A source is any iterable of frames, (m,) float arrays with NaN where tracking was lost; a
bad header or row raises :class:`~ppl_ige.models.common.cli_support.CliError` (exit 2; the frames answered
before it stay answered).
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time

from .cli_support import CliError
from .goal_command import finite_cell

STDIN = "-"
LSL_PREFIX = "lsl:"
LSL_RESOLVE_S = 10.0
"""Seconds ``lsl:NAME`` waits for the stream to appear on the network."""
LSL_PULL_S = 1.0
"""Seconds one ``pull_sample`` waits before it is asked again."""

STREAM_EXCLUDES = ("observations", "target", "spot", "duration", "onset", "plot", "json")
"""Options of a goal command that ``--stream`` excludes (the attribute names)."""


def add_stream_option(p, what: str = "hand positions", columns: str = "x,y,z") -> None:
    """``--stream [-|lsl:NAME]`` of a goal command."""
    p.add_argument("--stream", nargs="?", const=STDIN, metavar="-|lsl:NAME",
                   help=f"infer online from {what} as they arrive: from standard input (-, the default: "
                        f"a header {columns}, then one CSV row per frame, empty or NaN cells where lost) "
                        "or from the Lab Streaming Layer stream NAME (needs pylsl: pip install "
                        "'ppl-ige[lsl]'); plans first, says 'ready' on stderr, then writes one JSON line "
                        "per frame: frame, posterior, map, p_map, seconds")


def check_stream_options(args) -> None:
    """The options ``--stream`` cannot go with, as one :class:`CliError`."""
    if args.stream is None:
        return
    given = [f"--{o}" for o in STREAM_EXCLUDES if getattr(args, o, None) not in (None, False)]
    if given:
        raise CliError(f"--stream reads frames as they arrive and writes one JSON line each; it excludes "
                       f"{', '.join(given)}")
    continuous = getattr(args, "goals", "grid") == "continuous"
    method = getattr(args, "method", "enumerate")
    if continuous and method != "smc":
        raise CliError("--goals continuous has a target anywhere on the table, which enumeration cannot "
                       "list: use --method smc")
    if not continuous and method != "enumerate":
        raise CliError(f"--stream over the scene's goals updates the exact posterior frame by frame: "
                       f"--method {method} is not available with it (use enumerate, or --goals continuous "
                       "--method smc)")
    if getattr(args, "timing", "free") not in ("free", "fixed"):
        raise CliError(f"--stream infers the timing on the grid: --timing {args.timing} is not available "
                       "with it (use free or fixed)")
    lsl = args.stream.startswith(LSL_PREFIX) and len(args.stream) > len(LSL_PREFIX)
    if not (args.stream == STDIN or lsl):
        raise CliError(f"--stream must be - (standard input) or lsl:NAME, got {args.stream[:80]!r}")
    if lsl:
        lsl_module()                                     # pylsl missing is an error before any planning


# -- sources --------------------------------------------------------------------------------

def parse_row(cells, columns, where: str):
    """One CSV row as an (m,) float array, NaN where a cell is empty or NaN (a lost frame)."""
    import numpy as np

    if len(cells) != len(columns):
        raise CliError(f"{where} has {len(cells)} cells, expected {len(columns)} ({','.join(columns)})")
    out = np.full(len(columns), np.nan)
    for j, cell in enumerate(cells):
        cell = cell.strip()
        if cell == "" or cell.lower() == "nan":
            continue
        out[j] = finite_cell(cell, where)
    return out


MAX_LINE_CHARS = 10_000
"""The longest line a text stream may send (a frame of a few numbers is under 200 characters)."""


class TextFrames:
    """Frames from a text stream (standard input): a header naming ``columns``, then one CSV
    row per frame, read one line at a time (nothing is read before it is asked for).

    :param stream: a file-like object with ``readline``.
    :param columns: the header's names, e.g. ``("x", "y", "z")``.
    :param name: what the stream is called in messages.
    """

    def __init__(self, stream, columns, name: str = "--stream -"):
        self.stream, self.columns, self.name = stream, tuple(columns), name

    def __iter__(self):
        want = ",".join(self.columns)
        line_no, header = 0, None
        for line in iter(lambda: self.stream.readline(MAX_LINE_CHARS + 1), ""):
            line_no += 1
            if len(line) > MAX_LINE_CHARS:
                raise CliError(f"{self.name}: line {line_no} is longer than {MAX_LINE_CHARS:,} characters "
                               f"(a frame is {len(self.columns)} numbers)")
            row = next(csv.reader([line]), [])
            if not row:
                continue  # a blank line, as a file's blank rows are skipped
            if header is None:
                header = [c.strip().lower().lstrip("\ufeff") for c in row]
                if header != list(self.columns):
                    raise CliError(f"{self.name}: the header must be {want}, got {line.strip()}")
                continue
            yield parse_row(row, self.columns, f"{self.name}: line {line_no}")
        if header is None:
            raise CliError(f"{self.name}: no header (expected {want}) before the end of the stream")


class LslFrames:
    """Frames from a Lab Streaming Layer inlet: one sample of ``len(columns)`` channels per
    frame, NaN channels where tracking was lost. The stream ends when the inlet reports it
    lost (pylsl's ``LostError``) or raises ``EOFError``.

    :param inlet: an object with ``pull_sample(timeout=...) -> (sample, timestamp)``, sample
        None when nothing arrived in time (a ``pylsl.StreamInlet``, or a stub in tests).
    :param columns: the channels' names, for messages.
    :param name: what the stream is called in messages.
    """

    def __init__(self, inlet, columns, name: str = "lsl", end_errors: tuple = ()):
        self.inlet, self.columns, self.name = inlet, tuple(columns), name
        self.end_errors = (EOFError, *end_errors)

    def __iter__(self):
        import numpy as np

        n = 0
        while True:
            try:
                sample, _ = self.inlet.pull_sample(timeout=LSL_PULL_S)
            except self.end_errors:
                return
            if sample is None:
                continue
            n += 1
            if len(sample) != len(self.columns):
                raise CliError(f"{self.name}: sample {n} has {len(sample)} channels, expected "
                               f"{len(self.columns)} ({','.join(self.columns)})")
            try:
                row = np.asarray(sample, dtype=float)
            except (TypeError, ValueError):
                raise CliError(f"{self.name}: sample {n} is not numeric") from None
            if np.isinf(row).any():
                raise CliError(f"{self.name}: sample {n} is not finite")
            yield row


def lsl_module():
    """The ``pylsl`` module.

    :raises CliError: pylsl is not installed (it is the optional extra ``ppl-ige[lsl]``).
    """
    try:
        import pylsl
    except ImportError:
        raise CliError("--stream lsl:NAME needs pylsl, which is not installed: pip install 'ppl-ige[lsl]'") \
            from None
    return pylsl


def open_lsl_inlet(name: str):
    """A ``pylsl.StreamInlet`` on the stream called ``name`` (found within :data:`LSL_RESOLVE_S`),
    and the exceptions that mean it ended.

    :raises CliError: pylsl is not installed, or no such stream answered.
    """
    pylsl = lsl_module()
    found = pylsl.resolve_byprop("name", name, timeout=LSL_RESOLVE_S)
    if not found:
        raise CliError(f"--stream lsl:{name}: no Lab Streaming Layer stream of that name found within "
                       f"{LSL_RESOLVE_S:g} s")
    lost = getattr(pylsl, "LostError", None) or getattr(getattr(pylsl, "util", None), "LostError", None)
    return pylsl.StreamInlet(found[0]), (lost,) if lost else ()


def frame_source(spec: str, columns, stdin=None):
    """The frames of ``--stream spec``: standard input (``-``) or ``lsl:NAME``."""
    if spec == STDIN:
        return TextFrames(stdin if stdin is not None else sys.stdin, columns)
    name = spec[len(LSL_PREFIX):]
    inlet, end_errors = open_lsl_inlet(name)
    return LslFrames(inlet, columns, f"--stream lsl:{name}", end_errors)


# -- the loop ---------------------------------------------------------------------------------

def continuous_frame_line(t: int, summary: dict, seconds: float) -> str:
    """The JSON line of frame ``t`` with continuous goals: the particles' mean, covariance and ESS."""
    mean = [float(v) for v in summary["mean"]]
    record = {"frame": int(t), "posterior": {"mean": mean, "covariance": [[float(v) for v in row]
                                                                          for row in summary["covariance"]],
                                             "ess": float(summary["ess"])},
              "map": mean, "p_map": None, "seconds": float(seconds)}
    try:
        return json.dumps(record, allow_nan=False)
    except ValueError:
        raise CliError(f"frame {t}: the posterior is not finite (NaN or infinity): check the frames' values "
                       "and units") from None


def run_continuous_stream(scene, args, columns, scene_atlas, check_row=None, stdin=None, stdout=None,
                          stderr=None) -> int:
    """``reach --stream --goals continuous``: the scene's plan atlas, then ``--particles``
    particles of :class:`~ppl_ige.goals.atlas_filter.ContinuousGoalSMC`, one JSON line per frame.

    :param scene_atlas: ``scene_atlas(scene)`` -> the plan atlas (the reaching family's
        :func:`ppl_ige.models.reaching.continuous.scene_atlas`, built once and cached), given by
        the command so that this shared module imports no family.
    """
    import numpy as np

    from ppl_ige.goals.atlas_filter import AtlasTables, ContinuousGoalSMC

    stdout = stdout if stdout is not None else sys.stdout
    stderr = stderr if stderr is not None else sys.stderr
    t0 = time.perf_counter()
    atlas = scene_atlas(scene)
    tables = AtlasTables(atlas, scene.sensor, scene.motion_noise, scene.frames)
    tables.rows(np.ones(0, bool))                    # the filter rows of a fully seen stream, before ready
    smc = ContinuousGoalSMC(tables, particles=args.particles, seed=args.seed)
    source = frame_source(args.stream, columns, stdin)
    stderr.write(f"ready: a target anywhere on the table, {args.particles} particles over a "
                 f"{atlas.shape[0]} x {atlas.shape[1]} plan atlas, in {time.perf_counter() - t0:.1f} s; "
                 "reading frames\n")
    stderr.flush()
    for row in source:
        start = time.perf_counter()
        t = smc.frame
        if t >= scene.frames:
            raise CliError(f"--stream {args.stream}: frame {t}: continuous goals follow the scene's "
                           f"{scene.frames}-frame plans (the timed model's grid goals have no such limit)")
        if check_row is not None and not math.isnan(row.sum()):
            check_row(row, f"--stream {args.stream}: frame {t}")
        summary = smc.update(row)
        stdout.write(continuous_frame_line(t, summary, time.perf_counter() - start) + "\n")
        stdout.flush()
    return 0


def frame_line(t: int, posterior, seconds: float) -> str:
    """The JSON line of frame ``t``: ``{"frame", "posterior", "map", "p_map", "seconds"}``."""
    k = int(posterior.argmax())
    record = {"frame": int(t), "posterior": [float(p) for p in posterior], "map": k,
              "p_map": float(posterior[k]), "seconds": float(seconds)}
    try:
        return json.dumps(record, allow_nan=False)
    except ValueError:
        raise CliError(f"frame {t}: the posterior is not finite (NaN or infinity): check the frames' values "
                       "and units") from None


def run_stream(scene, args, columns, what: str, check_row=None, stdin=None, stdout=None, stderr=None,
               place=None, convert=None) -> int:
    """Plan the timed model of ``scene``, say ready on stderr, then answer every frame of
    ``--stream`` with one JSON line (module docstring).

    :param columns: the CSV header (and the LSL channels).
    :param what: the goals' name in the ready line ("targets", "spots").
    :param check_row: optional ``check(row, where)`` raising :class:`CliError` for a frame that
        cannot be of this scene (wrong units).
    :param place: for a scene placed from the recording itself (a person's, whose start is where
        the hand rests first): ``place(frames so far) -> scene or None``. The command says ready
        at once, keeps the frames until ``place`` gives the scene, then plans and answers them
        (their lines come together, the first ``seconds`` including the plans).
    :param convert: optional ``convert(row) -> row`` applied to every frame first (units).
    """
    stdout = stdout if stdout is not None else sys.stdout
    stderr = stderr if stderr is not None else sys.stderr
    fixed = args.timing == "fixed"
    t0 = time.perf_counter()
    online = None if place is not None else _planned_online(scene, fixed)
    source = frame_source(args.stream, columns, stdin)
    ready = time.perf_counter() - t0
    if online is None:
        stderr.write(f"ready: the {what} are planned from where the hand starts (its first seen frames); "
                     "reading frames\n")
    else:
        stderr.write(f"ready: {_shape(scene, online.timed.grid, what, fixed)} planned in {ready:.1f} s; "
                     "reading frames\n")
    stderr.flush()
    waiting = []
    for row in source:
        start = time.perf_counter()
        if convert is not None:
            row = convert(row)
        if check_row is not None and not math.isnan(row.sum()):
            t = len(waiting) if online is None else online.frame
            check_row(row, f"--stream {args.stream}: frame {t}")
        if online is None:
            waiting.append(row)
            placed = place(waiting)
            if placed is None:
                continue
            online = _planned_online(placed, fixed)
            rows, waiting = waiting, []
        else:
            rows = [row]
        for r in rows:
            t = online.frame
            posterior = online.update(r)
            stdout.write(frame_line(t, posterior, time.perf_counter() - start) + "\n")
            stdout.flush()
    return 0


def _planned_online(scene, fixed: bool):
    """The :class:`~ppl_ige.goals.timing.OnlineTimedPosterior` of ``scene``'s timed plans."""
    import ppl_ige as ige
    from ppl_ige.goals.timing import OnlineTimedPosterior, plan_timed

    from .goal_command import max_recording_frames

    with ige.handlers.cache():
        timed = plan_timed(scene, scene.timing_grid())
    return OnlineTimedPosterior(scene, timed, fixed=fixed, frames=max_recording_frames(scene))


def _shape(scene, grid, what: str, fixed: bool) -> str:
    if fixed:
        return f"{scene.n_goals} {what} (the fixed-timing lesion)"
    return f"{scene.n_goals} {what} x {grid.n_durations} durations x {grid.n_onsets} onsets"
