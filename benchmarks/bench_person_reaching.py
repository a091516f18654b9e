"""People's reaches (issue 26): the person's goal model against three baselines on actor A's
``valid`` reaches of the human-reaching data, everything tuned on actor A's ``train`` only.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_person_reaching.py [--data DIR] [--scene FIT.json | --fit]
        [--processes 1|2] [--markdown benchmarks/results_person_reaching.md]
        [--figure docs/person_reaching.png]

Readers, each giving the predicted item (and P(item)) after every frame of a recording:

* the model without the fit: ``PersonScene`` with its defaults, the items of ``items.csv``,
  up from the items' plane, placed on each recording (``scene.placed``), read by
  ``timed_plan_and_infer`` with free timing ("model (default)") and its fixed-timing lesion
  ("..., fixed timing"); the MAP item is the argmax (lowest index on ties);
* with the fit (``--scene``, a scene file of ``ppl-ige fit reach`` on ``train``, or ``--fit``, the
  same fit made in this run): the same two, and the straight-path lesion ("..., straight paths":
  the fitted scene without its via-point, every other fitted value kept), and, for a scene whose
  paths bend in each reach's frame, the same scene with the via-point of the fit before (one offset
  in the camera's frame, :func:`~ppl_ige.models.reaching.person_path.mid_path_offset` on ``train``,
  every other fitted value kept: "..., offset in the camera's frame");
* the baselines of :mod:`ppl_ige.models.reaching.person_baselines`: nearest item, heading,
  and the nearest neighbour of the movement so far among the ``train`` reaches; their
  temperatures (for probabilities) tuned on ``train`` (the nearest neighbour leave-one-out).

The metrics and their intervals (BCa bootstrap over recordings) are those of
:mod:`ppl_ige.models.reaching.person_metrics`. The example recording of the figure is the first
``valid`` reach of ``recordings.csv`` (chosen before any result). The wall time of each
``timed_plan_and_infer`` call (planning and inference of one recording) is reported as a model
check, not as evidence. The data folder: ``--data`` or the environment variable
``PPL_IGE_HUMAN_REACHING``; ``--limit N`` reads only the first N ``valid`` reaches (a quick look,
not the benchmark).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ppl_ige.models.reaching import person_baselines as B
from ppl_ige.models.reaching import person_metrics as M

TARGETS = {"acc": {0.25: 0.80, 0.5: 0.95, 0.75: 0.98, 1.0: 0.98}, "log_p_half": -0.25,
           "wrong_confident": 0.02}
"""The issue's targets, set for the second person's reaches (not in the shared folder)."""
CURVE = np.round(np.arange(0.05, 1.0001, 0.05), 2)


class BenchError(Exception):
    """A bad option or data folder: one line, exit status 2."""


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default=os.environ.get("PPL_IGE_HUMAN_REACHING"),
                   help="the human-reaching folder (items.csv, recordings.csv); "
                        "default $PPL_IGE_HUMAN_REACHING")
    p.add_argument("--scene", help="a fitted person's scene (JSON of `ppl-ige fit reach`)")
    p.add_argument("--fit", action="store_true",
                   help="fit the scene on the train reaches in this run (ppl-ige fit reach's fit_person) "
                        "instead of reading --scene")
    p.add_argument("--save-fit", help="with --fit: also write the fitted scene there (JSON)")
    p.add_argument("--units", default="cm", help="the recordings' units (default cm, the data's)")
    p.add_argument("--rate", type=float, default=20.0, help="frames a second (default 20, the data's)")
    p.add_argument("--processes", type=int, default=1, help="processes for the model's readings (1 or 2)")
    p.add_argument("--limit", type=int, help="only the first N valid reaches (a quick look)")
    p.add_argument("--markdown", default="benchmarks/results_person_reaching.md",
                   help="the results page ('' none)")
    p.add_argument("--figure", default="docs/person_reaching.png", help="the figure ('' none)")
    p.add_argument("--resamples", type=int, default=9999, help="bootstrap resamples (default 9999)")
    return p.parse_args(argv)


def load(args):
    """The items, the default scene, the fitted scene (or None), and the train and valid reaches."""
    from ppl_ige.models.reaching.person_data import PersonDataError, read_demonstrations, read_items
    from ppl_ige.models.reaching.person_scene import PersonScene, table_normal

    if not args.data:
        raise BenchError("--data: name the human-reaching folder (or set PPL_IGE_HUMAN_REACHING)")
    if args.processes not in (1, 2):
        raise BenchError(f"--processes must be 1 or 2, got {args.processes}")
    folder = Path(args.data)
    try:
        items, names = read_items(folder / "items.csv", args.units)
        split = {s: read_demonstrations(folder / "recordings.csv", len(items), args.units, args.rate, split=s,
                                        progress=True) for s in ("train", "valid")}
        base = PersonScene(items, args.rate, units=args.units, up=tuple(table_normal(items)),
                           up_source="items", target_names=names)
    except (PersonDataError, ValueError, OSError) as e:
        raise BenchError(str(e)) from None
    fitted = None
    if args.fit and args.scene:
        raise BenchError("--fit and --scene exclude each other")
    if args.fit:
        from ppl_ige.models.reaching.person_fit import fit_person

        result = fit_person(base, split["train"].usable, split["train"].skipped, seed=0, progress=True)
        fitted, args.fit_record = result.scene, result.record
        if args.save_fit:
            fitted.save(args.save_fit)
    if args.scene:
        try:
            fitted = PersonScene.load(args.scene)
        except (ValueError, OSError) as e:
            raise BenchError(f"--scene {args.scene}: {e}") from None
        if fitted.targets.shape != items.shape or not np.allclose(fitted.targets, items, atol=1e-9):
            raise BenchError(f"--scene {args.scene}: its targets are not the items of {folder / 'items.csv'}")
        args.fit_record = fitted.fit  # the page reports the fit the scene file carries
        if fitted.rate_hz != args.rate:
            raise BenchError(f"--scene {args.scene}: rate {fitted.rate_hz:g} Hz, the data's --rate is "
                             f"{args.rate:g}")
    valid = split["valid"].usable[:args.limit] if args.limit else split["valid"].usable
    return items, base, fitted, split["train"], valid


# ----------------------------------------------------------------------------- readings


def _infer(job):
    """One recording through ``timed_plan_and_infer``: (probs (n, K), wall seconds)."""
    from ppl_ige.models.common.goal_command import timed_plan_and_infer
    from ppl_ige.models.reaching.person_scene import PersonScene
    from ppl_ige.threads import torch_threads

    scene_dict, observed, timing = job
    scene = PersonScene.from_dict(scene_dict).placed(observed)
    with torch_threads(1):
        t0 = time.perf_counter()
        res = timed_plan_and_infer(scene, observed, timing=timing)
        return res["probs"], time.perf_counter() - t0


def model_readings(scene, valid, timing, label, processes):
    """Per recording ``{"labels", "probs"}`` and the per-call seconds of one model variant."""
    jobs = [(scene.to_dict(), d.observed, timing) for d in valid]
    if processes > 1:
        with ProcessPoolExecutor(processes) as pool:
            out = list(tqdm(pool.map(_infer, jobs), total=len(jobs), desc=label, unit="rec"))
    else:
        out = [_infer(j) for j in tqdm(jobs, desc=label, unit="rec")]
    return [{"labels": p.argmax(1), "probs": p} for p, _ in out], [s for _, s in out]


def baseline_readings(items, train, valid):
    """Per baseline, per valid recording ``{"labels", "probs"}``; the temperatures tuned on train."""
    ys, ks = [d.observed for d in train.usable], train.items
    readers = [B.NearestItem(items), B.Heading(items), B.NearestNeighbour(items, ys, ks)]
    out, temperatures = {}, {}
    for r in tqdm(readers, desc="baselines (tuned on train)"):
        temperatures[r.name] = B.tune_temperature(r, ys, ks, leave_one_out=isinstance(r, B.NearestNeighbour))
        name = "nearest neighbour (train)" if isinstance(r, B.NearestNeighbour) else r.name
        out[name] = [{"labels": r.labels(d.observed), "probs": r.probs(d.observed)} for d in valid]
    return out, temperatures


def summaries(readings, valid, resamples):
    """Per reader, :func:`person_metrics.summarize` of its recordings, and the recordings' scores."""
    out, scores = {}, {}
    for name, rs in tqdm(readings.items(), desc="metrics (bootstrap)"):
        scores[name] = [M.recording_scores(r["labels"], r["probs"], d.item) for r, d in zip(rs, valid)]
        out[name] = M.summarize(scores[name], n_resamples=resamples)
    return out, scores


def paired(scores, reference, resamples) -> str:
    """The markdown table of ``reference`` minus every other reader, recording by recording
    (accuracy at 25 % and 50 %, log P(true) at half), with BCa intervals over recordings."""
    lines = [f"| {reference} minus | acc 25 % | acc 50 % | mean log P(true) at 50 % |", "|---|---|---|---|"]
    ref = scores[reference]
    for name, sc in scores.items():
        if name == reference:
            continue
        cells = [_ci(M.bootstrap_interval([a.correct[i] - b.correct[i] for a, b in zip(ref, sc)],
                                          n_resamples=resamples), "{:+.2f}") for i in (0, 1)]
        lp = [a.log_p_half - b.log_p_half for a, b in zip(ref, sc)]
        cells.append(_ci(M.bootstrap_interval(lp, n_resamples=resamples), "{:+.3f}")
                     if np.isfinite(lp).all() else "-")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- reporting


def _ci(c, fmt="{:.2f}"):
    if c is None:
        return "-"
    return (fmt + " [" + fmt + ", " + fmt + "]").format(c["value"], c["low"], c["high"])


def table(summary) -> str:
    """The markdown table of every reader's figures (intervals: 95 % BCa over recordings)."""
    head = ("| reader | acc 25 % | acc 50 % | acc 75 % | acc 100 % | mean log P(true) at 50 % | "
            "P > 0.9 on a wrong item, frames past 25 % | ECE |")
    lines = [head, "|" + "---|" * 8]
    for name, s in summary.items():
        acc = [_ci(s["accuracy"][f]) for f in M.FRACTIONS]
        floored = f" ({s['floored']} floored)" if s["floored"] else ""
        lines.append(f"| {name} | " + " | ".join(acc) + f" | {_ci(s['log_p_half'], '{:.3f}')}{floored} | "
                     f"{_ci(s['wrong_confident'], '{:.3f}')} | {_ci(s['ece'], '{:.3f}')} |")
    t = TARGETS
    lines.append("| *issue's target (second person)* | "
                 + " | ".join(f">= {t['acc'][f]:.2f}" for f in M.FRACTIONS)
                 + f" | >= {t['log_p_half']} | <= {t['wrong_confident']} | - |")
    return "\n".join(lines)


def accuracy_curve(rs, valid):
    """The share of recordings whose MAP item is right at each fraction of :data:`CURVE`."""
    return np.array([np.mean([r["labels"][M.frame_at(len(r["labels"]), f)] == d.item
                              for r, d in zip(rs, valid)]) for f in CURVE])


def figure(path, readings, summary, valid, example_reader, names, rate):
    """Accuracy against the fraction of the reach, the reliability diagram, an example posterior."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8))
    styles, colours = {}, {}
    for name in readings:                      # a lesion in its model's colour, dashed
        key = name.replace(", fixed timing", "").replace(", straight paths", "")
        colours.setdefault(key, plt.get_cmap("tab10")(len(colours)))
        ls = "--" if "fixed" in name else ":" if "straight" in name else "-"
        styles[name] = dict(color=colours[key], ls=ls)
        ax[0].plot(CURVE, accuracy_curve(readings[name], valid), marker=".", label=name, **styles[name])
    tf = list(TARGETS["acc"])
    ax[0].plot(tf, [TARGETS["acc"][f] for f in tf], "kx", ms=9, mew=2,
               label="issue's targets (second person)")
    ax[0].set(xlabel="fraction of the reach seen", ylabel="MAP item correct (share of recordings)",
              title=f"accuracy, actor A valid ({len(valid)} reaches)", ylim=(0, 1.02))
    ax[0].axhline(1 / len(names), color="grey", lw=0.8, ls=":")
    ax[0].legend(fontsize=7, loc="lower right")
    ax[1].plot([0, 1], [0, 1], color="grey", lw=0.8, ls=":")
    for name, s in summary.items():
        r = s["reliability"]
        if r is None:
            continue
        seen = r["count"] > 0
        ax[1].plot(r["confidence"][seen], r["accuracy"][seen], label=name, lw=1.2, **styles[name])
        ax[1].scatter(r["confidence"][seen], r["accuracy"][seen], s=r["count"][seen],
                      color=styles[name]["color"], alpha=0.6, zorder=3)
    ax[1].set(xlabel="MAP probability (bin mean)", ylabel="MAP item correct (share of frames)",
              title="reliability (frames at 10 %, ..., 100 % of each reach; area: frames)", xlim=(0, 1.02),
              ylim=(0, 1.02))
    ax[1].legend(fontsize=7, loc="upper left")
    d, p = valid[0], readings[example_reader][0]["probs"]
    t = np.arange(len(p)) / rate
    for k in range(p.shape[1]):
        ax[2].plot(t, p[:, k], lw=2.6 if k == d.item else 1.0, color="black" if k == d.item else None,
                   label=f"{names[k]}" + (" (true)" if k == d.item else ""))
    ax[2].plot(t, readings["heading"][0]["probs"][:, d.item], color="black", ls=":", lw=1.2,
               label="heading: P(true)")
    for f in M.FRACTIONS[:-1]:
        ax[2].axvline(M.frame_at(len(p), f) / rate, color="grey", lw=0.6, ls=":")
    ax[2].set(xlabel="time (s)", ylabel="P(item | frames so far)", ylim=(-0.02, 1.02),
              title=f"{example_reader}: {d.file}")
    ax[2].legend(fontsize=7, loc="center right")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _seconds(name, s):
    return (f"| {name} | {statistics.median(s):.2f} | {min(s):.2f} | {max(s):.2f} | {len(s)} |")


def page(args, summary, differences, seconds, temperatures, train, valid, wall, started) -> str:
    """The results page (markdown)."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--", "models", "ppl_ige", "benchmarks"],
                           capture_output=True, text=True).stdout.strip()
    import torch

    cmd = "OPENBLAS_NUM_THREADS=1 python benchmarks/bench_person_reaching.py " + " ".join(sys.argv[1:])
    lines = [
        "# People's reaches (human-reaching, actor A)", "",
        "`benchmarks/bench_person_reaching.py` (issue 26): the person's goal model (`PersonScene`, the timed "
        "model: goal, duration and onset inferred) against its fixed-timing lesion and three baselines.", "",
        f"**Run**: {started:%Y-%m-%d %H:%M} UTC, {platform.machine()} ({os.cpu_count()} cores shared "
        f"with other work; load average {os.getloadavg()[0]:.1f} at the end), torch {torch.__version__}, "
        f"Python {platform.python_version()}; commit {commit}{' plus uncommitted edits' if dirty else ''}. "
        f"Whole run: {wall:.0f} s wall.", "", "```", cmd, "```", "",
        f"**Tuning set**: actor A's `train` reaches ({len(train.usable)} usable, {len(train.skipped)} "
        "skipped): the nearest neighbour's training set and every baseline temperature (nearest "
        "neighbour: leave-one-out)"
        + (f"; the fitted scene `{args.scene}` (`ppl-ige fit reach` on `train`)." if args.scene else
           "; the fit (`--fit`: `fit_person` on all `train` reaches, seed 0, in this run)." if args.fit
           else ".")
        + f" **Evaluation set**: actor A's `valid` reaches ({len(valid)} recordings), seen by nothing above. "
        "The issue's targets are for a second person's reaches, which the shared folder does not hold: "
        "the row of targets is what they would be measured against, not a like-for-like comparison.", "",
        "Definitions (fixed before any result; `ppl_ige.models.reaching.person_metrics`): the reader's "
        "MAP item after the first ceil(f n) frames of an n-frame recording; mean log P(true item) at half "
        f"the reach, floored at log {M.LOG_FLOOR:g}; the share of frames t >= ceil(n/4) at which a wrong "
        "item has P > 0.9, averaged over recordings; ECE over the frames at 10 %, 20 %, ..., 100 % of "
        "each reach, 10 equal bins. "
        f"Intervals: 95 % BCa bootstrap over recordings ({args.resamples} resamples); `[v, v]` where every "
        "recording scores the same.", "",
        table(summary), "",
        "Paired differences, recording by recording (95 % BCa over recordings; an interval that holds "
        "0 is no evidence of a difference):", "",
        differences, "",
        "Baseline temperatures (tuned on train, for their probabilities; their labels do not depend on "
        "them): "
        + ", ".join(f"{k} {v:.4g}" for k, v in temperatures.items()) + ".", "",
        "Model check (not evidence): wall seconds of one `timed_plan_and_infer` call (planning every item "
        "at every duration and inferring, one recording), torch 1 thread:", "",
        "| reader | median (s) | min | max | recordings |", "|---|---|---|---|---|",
        *[_seconds(k, v) for k, v in seconds.items()], "",
    ]
    if getattr(args, "fit_record", None):
        rec = args.fit_record
        where = "this run" if args.fit else f"the run that wrote `{args.scene}`"
        cpu = f", {rec['cpu_seconds']:.0f} CPU s" if "cpu_seconds" in rec else ""
        used = rec["recordings"]["used"]
        lines += [f"The fit on `train` ({used} reaches, {rec['seconds']:.0f} s wall{cpu} "
                  f"in {where}; 90 % intervals; noise by profile likelihood with a basic bootstrap over "
                  "recordings, Fitts' law by NUTS):", "",
                  "| parameter | value | 90 % interval | unit |", "|---|---|---|---|"]
        for k, v in rec["parameters"].items():
            if isinstance(v["value"], list):  # the path's via-point: a row per coordinate
                lines += [f"| {k}.{a} | {x:.4g} | {lo:.4g} .. {hi:.4g} | {v['unit']} |"
                          for a, x, lo, hi in zip(("up", "side") if len(v["value"]) == 2 else "xyz",
                                                  v["value"], *v["interval"])]
                continue
            iv = v.get("interval")
            text = f"{iv[0]:.4g} .. {iv[1]:.4g}" if iv else "grid " + "/".join(f"{g:g}" for g in v["grid"])
            edge = " (at the searched grid's edge)" if v.get("at_grid_edge") else ""
            lines.append(f"| {k} | {v['value']:.4g}{edge} | {text} | {v['unit']} |")
        lm, diag = rec["log_marginal_per_recording"], rec["diagnostics"]
        rhat = max((d["r_hat"] for d in diag.values() if isinstance(d, dict)), default=float("nan"))
        lines += ["", "Log marginal likelihood per reach on the search subset "
                  f"({lm['recordings']} train "
                  f"reaches): {lm['before']:.1f} with the defaults, {lm['after']:.1f} fitted. "
                  "NUTS: max R-hat "
                  f"{rhat:.3f}, {diag.get('divergences', 0)} divergences.", ""]
    if args.figure:
        rel = os.path.relpath(args.figure, Path(args.markdown).parent)
        lines += [f"![accuracy, reliability, an example]({rel})", ""]
    return "\n".join(lines)


def main(argv=None):
    args = parse_args(argv)
    started, t0 = datetime.datetime.now(datetime.timezone.utc), time.perf_counter()
    try:
        items, base, fitted, train, valid = load(args)
    except BenchError as e:
        print(f"bench_person_reaching: {e}", file=sys.stderr)
        return 2
    names = base.target_names or tuple(str(k) for k in range(len(items)))
    readings, seconds = {}, {}
    scenes = [("model (default)", base)] + ([("model (fit)", fitted)] if fitted is not None else [])
    variants = [(label + suffix, scene, timing) for label, scene in scenes
                for timing, suffix in (("free", ""), ("fixed", ", fixed timing"))]
    if fitted is not None and fitted.curved:
        variants.append(("model (fit), straight paths", fitted.straight(), "free"))
    if fitted is not None and fitted.path_bend is not None:  # the via-point of the fit before the bend
        from ppl_ige.models.reaching.person_path import mid_path_offset

        world = tuple(mid_path_offset(train.usable, items, fitted, bootstrap=0).value)
        variants.append(("model (fit), offset in the camera's frame",
                         dataclasses.replace(fitted.straight(), path_offset=world), "free"))
    for name, scene, timing in variants:
        readings[name], seconds[name] = model_readings(scene, valid, timing, name, args.processes)
    base_readings, temperatures = baseline_readings(items, train, valid)
    readings.update(base_readings)
    summary, scores = summaries(readings, valid, args.resamples)
    differences = paired(scores, scenes[-1][0], args.resamples)
    print(table(summary))
    print(differences)
    for k, v in seconds.items():
        print(f"timed_plan_and_infer, {k}: median {statistics.median(v):.2f} s, "
              f"range {min(v):.2f}-{max(v):.2f} s")
    if args.figure:
        figure(args.figure, readings, summary, valid, scenes[-1][0], names, args.rate)
    wall = time.perf_counter() - t0
    print(f"wall time {wall:.0f} s")
    if args.markdown:
        text = page(args, summary, differences, seconds, temperatures, train, valid, wall, started)
        Path(args.markdown).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
