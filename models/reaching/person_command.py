"""``ppl-ige reach --body person`` and ``reach --scene person.json``: a person's recorded reach.

The body is the hand-space point mass of :mod:`ppl_ige.physics.point_hand`, placed from the
recording (:class:`~.person_scene.PersonScene`): the start where the hand first rests, the
goals the items of ``--targets`` (``x,y,z`` or ``name,x,y,z``), the recording's units
(``--units m|cm|mm``) and frame rate (``--rate HZ``), and the table's up direction from the
items' plane unless ``--up`` gives it. A fitted scene file (``ppl-ige fit reach --out``) holds
all of these. The posterior has one column per item, in the items file's order; ``--json``
adds ``items`` (their names, where the file has them), ``units``, ``rate_hz``, ``up``,
``up_source`` and ``fitted``.
"""

from __future__ import annotations

import math

from ..common.cli_support import CliError

UP_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
PERSON_ONLY = ("units", "rate", "up")
"""Options only ``--body person`` reads (attribute names)."""


def add_person_options(p, body: bool = True) -> None:
    """``--body`` (where ``body``), ``--units``, ``--rate`` and ``--up`` of ``reach`` and ``fit reach``."""
    if body:
        p.add_argument(
            "--body",
            choices=("arm", "person"),
            default="arm",
            help="arm (default): the built-in arm, or --mjcf; person: a person's recorded hand "
            "(--targets ITEMS.csv, --units, --rate, --observations or --stream)",
        )
    p.add_argument(
        "--units",
        choices=("m", "cm", "mm"),
        default=None,
        help="with --body person: the units of the recordings and --targets (default m)",
    )
    p.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="with --body person: the recording's frames per second (10-60)",
    )
    p.add_argument(
        "--up",
        metavar="AXIS|X,Y,Z",
        help="with --body person: the table's up direction in the recording's frame: x, y, z, -x, "
        "-y, -z or three numbers (default: the normal of the items' plane, toward the camera "
        "at the frame's origin)",
    )


def person_scene(args):
    """The person's scene of ``reach``'s options: ``--body person`` with ``--targets``, ``--units``,
    ``--rate`` and ``--up``, or a ``--scene`` file with a ``"person"`` key; None otherwise."""
    from ..common.scene_files import read_scene_json
    from .person_scene import PersonScene, is_person_scene

    given = [f"--{o}" for o in PERSON_ONLY if getattr(args, o, None) is not None]
    if getattr(args, "body", "arm") == "person":
        if args.scene is not None or args.mjcf is not None:
            raise CliError(
                "--body person builds the person's scene from --targets, --units and --rate; it "
                "excludes --scene and --mjcf (a fitted scene file: --scene alone)"
            )
        return person_scene_from_options(args.targets, args.units, args.rate, args.up)
    if args.scene is not None:
        try:
            d = read_scene_json(args.scene)
        except ValueError as e:
            raise CliError(f"--scene: {e}") from None
        if is_person_scene(d):
            if given:
                raise CliError(
                    f"{', '.join(given)}: the scene file {args.scene} holds its own units, rate and up"
                )
            try:
                return PersonScene.load(args.scene)
            except ValueError as e:
                raise CliError(f"--scene: {e}") from None
    if given:
        raise CliError(
            f"{', '.join(given)} {'is' if len(given) == 1 else 'are'} for --body person (a person's "
            "recording)"
        )
    return None


def parse_up(text: str):
    """``--up``: an axis name (``y``, ``-z``) or ``X,Y,Z`` -> a unit 3-vector."""
    t = text.strip().lower()
    sign = -1.0 if t.startswith("-") else 1.0
    if t.lstrip("+-") in UP_AXES:
        return tuple(sign * v for v in UP_AXES[t.lstrip("+-")])
    try:
        v = [float(c) for c in t.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(c) for c in v) or math.hypot(*v) < 1e-9:
        raise CliError(
            f"--up must be x, y, z, -x, -y, -z or three numbers X,Y,Z (not all 0), got {text[:40]!r}"
        )
    n = math.hypot(*v)
    return tuple(c / n for c in v)


def person_scene_from_options(targets: str, units: str | None, rate: float | None, up: str | None):
    """The unplaced :class:`~.person_scene.PersonScene` of ``--targets``, ``--units``, ``--rate``
    and ``--up`` (with the model's default parameters)."""
    from .person_data import PersonDataError, read_items
    from .person_scene import RATE_RANGE_HZ, PersonScene, table_normal

    if targets is None or rate is None:
        missing = [o for o, v in (("--targets ITEMS.csv", targets), ("--rate HZ", rate)) if v is None]
        raise CliError(
            f"--body person needs {' and '.join(missing)} (the items and the recording's frame rate)"
        )
    if not (math.isfinite(rate) and RATE_RANGE_HZ[0] <= rate <= RATE_RANGE_HZ[1]):
        raise CliError(
            f"--rate must be {RATE_RANGE_HZ[0]:g}-{RATE_RANGE_HZ[1]:g} frames a second, got {rate:g}"
        )
    units = units or "m"
    try:
        items, names = read_items(targets, units)
    except PersonDataError as e:
        raise CliError(str(e)) from None
    if up is not None:
        normal, source = parse_up(up), "given"
    else:
        try:
            normal, source = tuple(table_normal(items)), "items"
        except ValueError as e:
            raise CliError(f"--targets {targets}: {e}") from None
    try:
        return PersonScene(items, float(rate), units=units, up=normal, up_source=source, target_names=names)
    except ValueError as e:
        raise CliError(f"--targets {targets}: {e}") from None


def read_person_recording(scene, path: str, option: str = "--observations"):
    """A recording of ``scene``'s person, in metres, checked for plausibility (units, rate).

    :raises CliError: unreadable, or not a reach in the scene's units and rate.
    """
    import numpy as np

    from .person_data import PersonDataError, plausibility_problem, read_recording

    try:
        y = read_recording(path, scene.units, option)
    except PersonDataError as e:
        raise CliError(str(e)) from None
    problem = plausibility_problem(y, scene.rate_hz, scene.units)
    if problem is not None:
        raise CliError(f"{option} {path}: {problem}")
    seen = y[np.isfinite(y).all(-1)]
    far = float(np.abs(seen - scene.targets.mean(0)).max())
    if far > 3.0:
        raise CliError(
            f"{option} {path}: the hand is {far:.3g} m from the items: the recording and --targets "
            f"must share one frame and the units {scene.units}"
        )
    return y


def person_record(scene, placed, result) -> dict:
    """``reach --json``'s object for a person (the reach contract, one posterior column per item)."""
    from .records import reach_record

    record = reach_record(
        placed, placed.hand_start(), result["probs"], None, result["timing"], result["timing_summary"]
    )
    record.update(
        items=list(scene.target_names) if scene.target_names else None,
        units=scene.units,
        rate_hz=scene.rate_hz,
        up=list(scene.up),
        up_source=scene.up_source,
        fitted=scene.fit is not None,
        unreachable=result["unreachable"],
    )
    return record


def run_person(args, scene) -> int:
    """``reach`` on a person's recording: read, place, plan every item at every duration, infer."""
    from ..common.cli_support import print_json, save_figure
    from ..common.goal_command import leading_goals, timed_plan_and_infer, timing_line

    if args.target is not None or args.duration is not None or args.onset is not None:
        raise CliError(
            "--target, --duration and --onset simulate a reach; a person's scene reads one "
            "(--observations or --stream)"
        )
    if args.stream is not None:
        return _stream(scene, args)
    if args.observations is None:
        raise CliError("a person's scene needs --observations FILE.csv (the recorded hand) or --stream")
    observed = read_person_recording(scene, args.observations)
    try:
        placed = scene.placed(observed)
    except ValueError as e:
        raise CliError(f"--observations {args.observations}: {e}") from None
    result = timed_plan_and_infer(
        placed, observed, None, args.seed, args.method, args.particles, args.timing, allow_unreachable=True
    )
    probs = result["probs"]
    if args.plot:
        from .mjcf_scene import plot_posterior

        save_figure(
            plot_posterior,
            args.plot,
            probs,
            None,
            dt=placed.dt,
            title=f"P(item | hand so far): {args.observations}",
        )
    if args.json:
        print_json(person_record(scene, placed, result))
        return 0
    n = len(probs)
    names = scene.target_names or tuple(str(k) for k in range(len(scene.targets)))
    lines = [
        f"person: {len(names)} items ({', '.join(names)}), {n} frames at {scene.rate_hz:g} Hz, "
        f"{'fitted' if scene.fit else 'default'} parameters"
    ]
    marks = sorted({f for f in (0, n // 4, n // 2, 3 * n // 4, n - 1) if 0 <= f < n})
    lines += leading_goals(probs, marks, "items")
    lines.append(timing_line(result["timing_summary"]))
    lines.append(f"MAP item at the last frame: {int(probs[-1].argmax())} ({names[int(probs[-1].argmax())]})")
    if args.plot:
        lines.append(f"figure: {args.plot}")
    print("\n".join(lines))
    return 0


def _stream(scene, args) -> int:
    """``reach --stream`` for a person: frames in the scene's units; the plans once the start is seen."""
    import numpy as np

    from ..common.stream import run_stream
    from .person_scene import START_FRAMES

    def place(rows):
        y = np.asarray(rows)
        seen = np.isfinite(y).all(-1)
        if seen[:5].sum() < START_FRAMES and len(rows) < 5:
            return None
        try:
            return scene.placed(y)
        except ValueError as e:
            raise CliError(f"--stream {args.stream}: {e}") from None

    return run_stream(
        scene,
        args,
        ("x", "y", "z"),
        "items",
        place=place,
        convert=lambda row: np.asarray(row, dtype=float) * scene.metres_per_unit,
    )
