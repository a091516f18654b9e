"""How a person's paths bend (issue 26): which form of the via-point predicts the half-way point
of reaches to an item that the estimate did not see. Tuning-set analysis: actor A's ``train``
reaches only (the ``valid`` reaches are not read).

    python benchmarks/bench_person_paths.py [--data DIR] [--scene FIT.json]

For every ``train`` reach, ``r`` is where the hand is, from the start, when it has come half way
along the straight line to its item (:func:`~ppl_ige.models.reaching.person_path.half_way_offsets`)
and ``P_g r`` its part across the line. Each form predicts ``P_g r`` from a few numbers fitted by
least squares:

* ``none``: straight paths (0);
* ``camera``: one offset ``L`` in the camera's frame, ``P_g L`` (3 numbers; the fit before 24 Dec);
* ``reach``: a constant offset in each reach's frame, ``b_up û + b_side ŝ`` (2);
* ``reach x length``: the same as shares of the reach's length ``d``, ``d (b_up û + b_side ŝ)``
  (2; the scene's ``path_bend``);
* ``reach, affine in length``: ``(a_up + b_up d) û + (a_side + b_side d) ŝ`` (4);
* ``camera + reach``: ``P_g L + b_up û + b_side ŝ`` (5),

with ``û`` the up direction across the line and ``ŝ = ĝ × û``. The criterion, fixed before the
comparison: the RMS error over reaches of predicting the reaches to item k from the reaches to
the other five (leave one item out), the error of a reader that meets a new item. The scene
(``--scene``) gives ``up`` and places each recording's start; without it, up is the items' plane.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

FORMS = ("none", "camera", "reach", "reach x length", "reach, affine in length", "camera + reach")


def columns(row, form):
    """(3, p): the predicted ``P_g r`` is ``columns @ theta`` for the form's ``p`` numbers."""
    P, u, s, d = row["P"], row["u"], row["s"], row["d"]
    cam = [P[:, i] for i in range(3)]
    cols = {"none": [], "camera": cam, "reach": [u, s], "reach x length": [u * d, s * d],
            "reach, affine in length": [u, s, u * d, s * d], "camera + reach": cam + [u, s]}[form]
    return np.stack(cols, 1) if cols else np.zeros((3, 0))


def fit(rows, form):
    X = np.concatenate([columns(r, form) for r in rows])
    y = np.concatenate([r["Pr"] for r in rows])
    return np.linalg.lstsq(X, y, rcond=None)[0] if X.shape[1] else np.zeros(0)


def errors(rows, form, n_items):
    """In-sample RMS (m), leave-one-item-out RMS (m), per held-out item RMS (m), and the numbers."""
    theta = fit(rows, form)
    inside = [np.sum((r["Pr"] - columns(r, form) @ theta) ** 2) for r in rows]
    out, per_item = [], []
    for k in range(n_items):
        held = [r for r in rows if r["item"] == k]
        if not held:
            continue
        th = fit([r for r in rows if r["item"] != k], form)
        e = [np.sum((r["Pr"] - columns(r, form) @ th) ** 2) for r in held]
        out += e
        per_item.append(float(np.sqrt(np.mean(e))))
    return float(np.sqrt(np.mean(inside))), float(np.sqrt(np.mean(out))), per_item, theta


def main(argv=None):
    from ppl_ige.models.reaching.person_data import read_demonstrations, read_items
    from ppl_ige.models.reaching.person_path import half_way_offsets, reach_frame
    from ppl_ige.models.reaching.person_scene import PersonScene, table_normal

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default=os.environ.get("PPL_IGE_HUMAN_REACHING"),
                   help="the human-reaching folder")
    p.add_argument("--scene", help="a scene file (its up and start rule); default: up from the items")
    args = p.parse_args(argv)
    if not args.data:
        print("bench_person_paths: --data: name the human-reaching folder", file=sys.stderr)
        return 2
    folder = Path(args.data)
    items, names = read_items(folder / "items.csv", "cm")
    scene = (PersonScene.load(args.scene) if args.scene
             else PersonScene(items, 20.0, units="cm", up=tuple(table_normal(items)), target_names=names))
    demos = read_demonstrations(folder / "recordings.csv", len(items), "cm", 20.0, split="train").usable
    rows = []
    for d, found in zip(demos, half_way_offsets(demos, items, scene)):
        if found is None:
            continue
        r, g, length = found
        u, s = reach_frame(g, scene.up)
        P = np.eye(3) - np.outer(g, g)
        rows.append({"item": d.item, "Pr": P @ r, "P": P, "u": u, "s": s, "d": length})
    print(f"{len(rows)} train reaches that get half way (of {len(demos)}); RMS error of P_g r, cm")
    print("| form | numbers | in sample | leave one item out | per held-out item ("
          + ", ".join(names) + ") |")
    print("|---|---|---|---|---|")
    for form in FORMS:
        inside, out, per_item, theta = errors(rows, form, len(items))
        print(f"| {form} | {len(theta)} | {100 * inside:.2f} | {100 * out:.2f} | "
              + ", ".join(f"{100 * v:.2f}" for v in per_item) + " |")
    d = np.array([r["d"] for r in rows])
    print(f"reach lengths: {100 * d.min():.1f}-{100 * d.max():.1f} cm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
