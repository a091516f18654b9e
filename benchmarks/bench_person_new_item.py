"""A new item (issue 26): what the person's model and a classifier learned from reaches to five
items, read on reaches to the sixth. A stand-in, on the data we have, for "learn from one person,
read another": the second person's recordings are not in the shared folder, but a reach to an
item nobody showed the reader is also out of what it was trained on.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_person_new_item.py --scene person.json [--data DIR]
        [--markdown benchmarks/results_person_new_item.md]

For each item k (chosen before any result: all six, in items.csv's order), the tuning set is actor
A's ``train`` reaches to the other five items and the evaluation set actor A's ``valid`` reaches
to item k. Readers, all naming one of the six items after every frame:

* **model, paths learned without k**: the fitted scene (``--scene``, ``ppl-ige fit reach`` on
  ``train``) with its path's via-point (its bend, :func:`~ppl_ige.models.reaching.person_path.
  mid_path_bend`, or a scene's world-frame offset, ``mid_path_offset``) estimated again from the
  ``train`` reaches to the other five items only. The scene's other
  fitted values (noise, shape, Fitts' law: one number each for every item) came from all
  ``train`` reaches, item k's included: this run re-learns what is person-specific about the
  paths, not the whole fit;
* **model, straight paths**: the same scene without a via-point (nothing learned of the paths);
* **nearest neighbour (train without k)**: the nearest neighbour of the movement so far among the
  ``train`` reaches to the other five items (it can never name k: that is what a classifier of
  one person's habits does with a reach it has not seen);
* **heading** (its labels learn nothing; its temperature, for its probabilities, is tuned on the
  same five items' reaches).

Metrics and intervals as ``bench_person_reaching.py`` (:mod:`ppl_ige.models.reaching.person_metrics`:
95 % BCa over recordings).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import sys
import time
from pathlib import Path

import numpy as np
from bench_person_reaching import _ci as _cell  # the interval cell of the main person benchmark
from tqdm import tqdm

from ppl_ige.models.reaching import person_baselines as B
from ppl_ige.models.reaching import person_metrics as M


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default=os.environ.get("PPL_IGE_HUMAN_REACHING"),
                   help="the human-reaching folder; default $PPL_IGE_HUMAN_REACHING")
    p.add_argument("--scene", required=True, help="a fitted person's scene (`ppl-ige fit reach` on train)")
    p.add_argument("--markdown", default="benchmarks/results_person_new_item.md", help="the page ('' none)")
    p.add_argument("--resamples", type=int, default=9999, help="bootstrap resamples")
    return p.parse_args(argv)


def _read(scene, observed):
    from ppl_ige.models.common.goal_command import timed_plan_and_infer
    from ppl_ige.threads import torch_threads

    with torch_threads(1):
        p = timed_plan_and_infer(scene.placed(observed), observed, timing="free")["probs"]
    return {"labels": p.argmax(1), "probs": p}


def readings(fitted, train, valid):
    """Per reader, per valid recording ``{"labels", "probs"}``; and each item's re-learned offset."""
    from ppl_ige.models.reaching.person_path import mid_path_bend, mid_path_offset

    items = fitted.targets
    key, estimate = (("path_bend", mid_path_bend) if fitted.path_bend is not None
                     else ("path_offset", mid_path_offset))
    out = {k: [] for k in ("model, paths learned without k", "model, straight paths",
                           "nearest neighbour (train without k)", "heading")}
    offsets = {}
    straight = fitted.straight()
    for k in tqdm(range(len(items)), desc="held-out item", unit="item"):
        rest = [d for d in train if d.item != k]
        offsets[k] = estimate(rest, items, fitted, bootstrap=0).value
        learned = dataclasses.replace(straight, **{key: tuple(offsets[k])})
        nn = B.NearestNeighbour(items, [d.observed for d in rest], [d.item for d in rest])
        B.tune_temperature(nn, [d.observed for d in rest], [d.item for d in rest], leave_one_out=True)
        heading = B.Heading(items)  # its labels learn nothing; its temperature (for P) is tuned without k
        B.tune_temperature(heading, [d.observed for d in rest], [d.item for d in rest])
        for d in [d for d in valid if d.item == k]:
            out["model, paths learned without k"].append(_read(learned, d.observed))
            out["model, straight paths"].append(_read(straight, d.observed))
            out["nearest neighbour (train without k)"].append({"labels": nn.labels(d.observed),
                                                               "probs": nn.probs(d.observed)})
            out["heading"].append({"labels": heading.labels(d.observed), "probs": heading.probs(d.observed)})
    order = [d for k in range(len(items)) for d in valid if d.item == k]
    return out, offsets, order


def page(args, summary, offsets, fitted, n_valid, wall, started) -> str:
    lines = [
        "# A new item: paths learned without it (human-reaching, actor A)", "",
        "`benchmarks/bench_person_new_item.py` (issue 26; its docstring has the design). "
        f"**Run**: {started:%Y-%m-%d %H:%M} UTC, {os.cpu_count()} cores shared with other work (load "
        f"average {os.getloadavg()[0]:.1f} at the end); {wall:.0f} s wall.", "", "```",
        "OPENBLAS_NUM_THREADS=1 python benchmarks/bench_person_new_item.py --scene FIT.json", "```", "",
        "**Tuning set** for item k: actor A's `train` reaches to the other five items (the path's via-point,"
        " the nearest neighbour and its temperature); the scene's other values from "
        f"`{Path(args.scene).name}` "
        "(`ppl-ige fit reach` on all `train` reaches). **Evaluation set**: actor A's `valid` reaches to "
        f"item k; {n_valid} recordings over the six items. Intervals: 95 % BCa over recordings.", "",
        "| reader | acc 25 % | acc 50 % | acc 75 % | acc 100 % | mean log P(true) at 50 % |",
        "|---|---|---|---|---|---|",
    ]
    for name, s in summary.items():
        lines.append(f"| {name} | " + " | ".join(_cell(s["accuracy"][f]) for f in M.FRACTIONS)
                     + f" | {_cell(s['log_p_half'], '{:.3f}')} |")
    if fitted.path_bend is not None:
        full, what, axes = np.asarray(fitted.path_bend) * 100, "bend (% of the reach's length", ("up", "side")
    else:
        full, what, axes = np.asarray(fitted.path_offset) * 100, "offset (cm", ("x", "y", "z")
    lines += ["", f"The path's {what}; the fitted scene's, from all six: "
              f"({', '.join(f'{v:.2f}' for v in full)})) learned without each item:", "",
              "| held-out item | " + " | ".join(axes) + " |", "|---" * (len(axes) + 1) + "|"]
    names = fitted.target_names or tuple(str(k) for k in range(len(fitted.targets)))
    for k, v in offsets.items():
        lines.append(f"| {names[k]} | " + " | ".join(f"{100 * x:.2f}" for x in v) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    from ppl_ige.models.reaching.person_data import read_demonstrations
    from ppl_ige.models.reaching.person_scene import PersonScene

    args = parse_args(argv)
    if not args.data:
        print("bench_person_new_item: --data: name the human-reaching folder", file=sys.stderr)
        return 2
    started, t0 = datetime.datetime.now(datetime.timezone.utc), time.perf_counter()
    fitted = PersonScene.load(args.scene)
    if not fitted.curved:
        print(f"bench_person_new_item: --scene {args.scene} has no path via-point (fit it with fit reach)",
              file=sys.stderr)
        return 2
    folder = Path(args.data)
    split = {s: read_demonstrations(folder / "recordings.csv", len(fitted.targets), fitted.units,
                                    fitted.rate_hz, split=s).usable for s in ("train", "valid")}
    out, offsets, order = readings(fitted, split["train"], split["valid"])
    summary = {}
    for name, rs in out.items():
        scores = [M.recording_scores(r["labels"], r["probs"], d.item) for r, d in zip(rs, order)]
        summary[name] = M.summarize(scores, n_resamples=args.resamples)
    text = page(args, summary, offsets, fitted, len(order), time.perf_counter() - t0, started)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
