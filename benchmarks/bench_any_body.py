"""Benchmark for issue 10 ("any body"): the built-in plan before/after, and other MuJoCo bodies.

Two sections:

``builtin``
    The built-in scene's 16-target reaching plan (``ReachingScene.default()``,
    ``ppl_ige.plan(body, scene.task(arange(16)))``, no cache handler, a fresh scene and body
    per plan), each measurement in a fresh subprocess. With ``--old PATH`` (a checkout of
    another commit, e.g. ``git worktree add /tmp/old_ppl HEAD``) the same measurement runs
    on that code too, using this interpreter's site-packages with PATH's ``ppl_ige``,
    ``models`` and ``inference`` in front of the editable install (each child prints and
    checks where ``ppl_ige`` came from); new and old subprocesses alternate, round by round.
``models``
    New code only, in this process: gymnasium's pusher (a 7-joint arm, 8 goals) against the
    built-in 6-joint arm (8 of its targets), planned with ``ILQG()(body, ReachTask(site,
    targets))``; ``--humanoid`` adds gymnasium's humanoid's right arm (4 goals). Bodies are
    rebuilt for every plan; the models alternate within each round.

Torch runs with one thread (``ppl_ige.threads.torch_threads(1)``) and the children get
``OPENBLAS_NUM_THREADS=1`` (set it for this process too, as the other benchmarks do).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_any_body.py [--repeats 5] [--old /tmp/old_ppl]
        [--sections builtin,models] [--plans-per-process 2] [--model-repeats N] [--humanoid]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------- which code
def use_tree(root) -> None:
    """Import ``ppl_ige`` (and its ``models``/``inference`` subpackages) and the top-level
    ``models``/``tests`` packages from the checkout ``root``, ahead of any editable install."""
    import importlib.util

    root = Path(root).resolve()
    mapping = {"ppl_ige": root / "ppl_ige", "ppl_ige.models": root / "models",
               "ppl_ige.inference": root / "inference"}

    class TreeFinder:
        @classmethod
        def find_spec(cls, fullname, path=None, target=None):
            if fullname in mapping:
                p = mapping[fullname]
                return importlib.util.spec_from_file_location(
                    fullname, p / "__init__.py", submodule_search_locations=[str(p)])
            return None

    sys.meta_path[:] = [f for f in sys.meta_path if getattr(f, "__name__", "") != "_EditableFinder"]
    sys.meta_path.insert(0, TreeFinder)
    sys.path.insert(0, str(root))


def _check_tree(root) -> dict:
    import ppl_ige
    import ppl_ige.inference
    import ppl_ige.models

    root = Path(root).resolve()
    files = {m.__name__: m.__file__ for m in (ppl_ige, ppl_ige.models, ppl_ige.inference)}
    wrong = {k: v for k, v in files.items() if not Path(v).resolve().is_relative_to(root)}
    if wrong:
        raise RuntimeError(f"imported from outside {root}: {wrong}")
    return files


# ---------------------------------------------------------------------------- built-in plan (child)
def child_builtin(root, plans: int) -> None:
    """One process: ``plans`` cold 16-target plans of the built-in scene; one JSON line out."""
    t = time.perf_counter()
    use_tree(root)
    import numpy as np
    import torch

    import ppl_ige
    from ppl_ige.models.reaching.scene import ReachingScene
    from ppl_ige.threads import torch_threads

    files = _check_tree(root)
    imports = time.perf_counter() - t
    runs = []
    for _ in range(plans):
        t0 = time.perf_counter()
        scene = ReachingScene.default()
        body = scene.body
        task = scene.task(torch.arange(16))
        build = time.perf_counter() - t0
        with torch_threads(1), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            w0, c0 = time.perf_counter(), time.process_time()
            plan = ppl_ige.plan(body, task)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        reached = getattr(plan, "reached", None)
        runs.append({
            "wall": wall, "cpu": cpu, "build": build,
            "timing": {k: float(v) for k, v in plan.timing.items()},
            "iterations": np.asarray(plan.iterations).tolist(),
            "err_max_mm": 1e3 * float(np.max(plan.final_error)),
            "err_mean_mm": 1e3 * float(np.mean(plan.final_error)),
            "converged": int(np.sum(plan.converged)),
            "reached_all": None if reached is None else bool(np.all(reached)),
            "warnings": [str(w.message)[:160] for w in caught],
            "nx": int(body.nx), "T": int(plan.controls.shape[-2]),
        })
    print("RESULT " + json.dumps({"root": str(root), "files": files, "imports": imports,
                                  "load": os.getloadavg(), "runs": runs}))


def run_child(root, plans: int) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "osmesa"))
    env.pop("PYTHONPATH", None)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "builtin", "--root", str(root),
           "--plans-per-process", str(plans)]
    out = subprocess.run(cmd, cwd=str(root), env=env, capture_output=True, text=True)
    if out.returncode:
        raise RuntimeError(f"child for {root} failed ({out.returncode}):\n{out.stderr[-3000:]}")
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def section_builtin(args) -> None:
    trees = [("new", REPO)] + ([("old", Path(args.old).resolve())] if args.old else [])
    results = {name: [] for name, _ in trees}
    print(f"\n== built-in 16-target plan, cold, {args.repeats} rounds x {args.plans_per_process} plans "
          f"per fresh process; order alternates")
    for r in range(args.repeats):
        order = trees if r % 2 == 0 else trees[::-1]
        for name, root in order:
            res = run_child(root, args.plans_per_process)
            if r == 0:
                print(f"   {name}: ppl_ige from {res['files']['ppl_ige']}")
            results[name].append(res)
            walls = ", ".join(f"{x['wall']:.3f}" for x in res["runs"])
            print(f"   round {r + 1} {name}: wall {walls} s (load {res['load'][0]:.2f})", flush=True)
    rows = []
    for name, _ in trees:
        runs = [x for res in results[name] for x in res["runs"]]
        firsts = [res["runs"][0]["wall"] for res in results[name]]
        walls, cpus = [x["wall"] for x in runs], [x["cpu"] for x in runs]
        phases = {k: statistics.median(x["timing"].get(k, 0.0) for x in runs) for k in runs[-1]["timing"]}
        last = runs[-1]
        rows.append((name, statistics.median(walls), min(walls), statistics.median(firsts),
                     statistics.median(cpus), phases, last))
    print("\n| code | wall median (s) | min | median of first-in-process | CPU median | iterations | "
          "total goal-iter | max / mean error (mm) | converged | reached.all() |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, med, best, first, cpu, phases, last in rows:
        print(f"| {name} | {med:.3f} | {best:.3f} | {first:.3f} | {cpu:.3f} | {last['iterations']} | "
              f"{sum(last['iterations'])} | {last['err_max_mm']:.2f} / {last['err_mean_mm']:.2f} | "
              f"{last['converged']}/16 | {last['reached_all']} |")
    for name, *_, phases, last in rows:
        print(f"   {name} phases (median s): " + ", ".join(f"{k} {v:.3f}" for k, v in phases.items())
              + f"; nx {last['nx']}, T {last['T']}; warnings {len(last['warnings'])}")
    if len(rows) == 2:
        n, o = rows[0], rows[1]
        print(f"   new / old: wall median {n[1] / o[1]:.2f}, min {n[2] / o[2]:.2f}, CPU {n[4] / o[4]:.2f}")
        rnd = lambda res, k: statistics.median(x[k] for x in res["runs"])
        paired = [rnd(a, "wall") / rnd(b, "wall") for a, b in zip(results["new"], results["old"])]
        paired_cpu = [rnd(a, "cpu") / rnd(b, "cpu") for a, b in zip(results["new"], results["old"])]
        print(f"   paired by round (the two processes of one round run back to back): new / old wall "
              f"median {statistics.median(paired):.2f} (range {min(paired):.2f}-{max(paired):.2f}), "
              f"CPU median {statistics.median(paired_cpu):.2f} "
              f"(range {min(paired_cpu):.2f}-{max(paired_cpu):.2f})")
        for k in n[5]:
            if k in o[5] and o[5][k] > 0:
                print(f"      {k}: {n[5][k]:.3f} / {o[5][k]:.3f} s = {n[5][k] / o[5][k]:.2f}")


# ---------------------------------------------------------------------------- other bodies (new code)
def _gym_asset(name):
    import importlib.util

    spec = importlib.util.find_spec("gymnasium")
    if spec is None:
        raise SystemExit("the models section needs gymnasium (pip install -e '.[test]')")
    return Path(spec.submodule_search_locations[0]) / "envs" / "mujoco" / "assets" / name


def pusher_case(folder, n=8):
    """gymnasium's pusher with a site between the fingertips; targets: the fingers at ``n``
    poses with the 7 arm joints moved within +-0.3 rad of qpos0 (seed 0)."""
    import mujoco

    from ppl_ige.physics import body_from_mjcf
    from tests.models.reaching.test_public_models import _targets_near

    spec = mujoco.MjSpec.from_file(str(_gym_asset("pusher.xml")))
    spec.body("tips_arm").add_site(name="fingers", pos=[0.1, 0, 0])
    path = Path(folder) / "pusher.xml"
    path.write_text(spec.to_xml())
    model = spec.compile()
    joints = [model.joint(j).name for j in range(7)]
    targets = _targets_near(model, model.qpos0, joints, "fingers", n, 0.3, seed=0)

    def make():
        return body_from_mjcf(path, "fingers", frame_skip=5, horizon=50)

    return "pusher (7 joints)", make, "fingers", targets


def arm_case(n=8):
    """The built-in scene's 6-joint arm and its first ``n`` targets, its own horizon."""
    from ppl_ige.models.reaching.scene import ReachingScene

    scene = ReachingScene.default()
    return ("built-in arm (6 joints)", lambda: ReachingScene.default().body, scene.sites[0],
            scene.targets[:n].copy())


def humanoid_case(folder, n=4):
    """gymnasium's humanoid's right arm, torso welded, hinges inside their limits; ``n`` targets
    from the right arm's 3 joints moved +-0.6 rad (the helpers of test_public_models)."""
    import mujoco

    from ppl_ige.physics import body_from_mjcf
    from tests.models.reaching.test_public_models import _inside_limits, _targets_near

    spec = mujoco.MjSpec.from_file(str(_gym_asset("humanoid.xml")))
    spec.body("right_lower_arm").add_site(name="right_hand", pos=[0.18, 0.18, 0.18])
    w = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1="torso", objtype=mujoco.mjtObj.mjOBJ_BODY)
    w.solref, w.solimp = [0.006, 1.0], [0.99, 0.999, 0.001, 0.5, 2.0]
    path = Path(folder) / "humanoid.xml"
    path.write_text(spec.to_xml())
    model = spec.compile()
    start = _inside_limits(model)
    q0 = model.qpos0.copy()
    for name, v in start.items():
        q0[model.joint(name).qposadr[0]] = v
    arm = ("right_shoulder1", "right_shoulder2", "right_elbow")
    targets = _targets_near(model, q0, arm, "right_hand", n, 0.6, seed=0)
    def make():
        return body_from_mjcf(path, "right_hand", start=start, frame_skip=5, horizon=30)

    return "humanoid right arm (3 joints)", make, "right_hand", targets


def step_us(body, steps=2000):
    """Microseconds per control step (``frame_skip`` mj_steps) from the start, holding zero controls."""
    import mujoco

    d = mujoco.MjData(body.model)
    d.qpos[:] = body.start[: body.nq]
    c = time.process_time()
    for _ in range(steps):
        mujoco.mj_step(body.model, d, nstep=body.frame_skip)
    return (time.process_time() - c) / steps * 1e6


def plan_case(make_body, site, targets):
    import numpy as np

    from ppl_ige.planning import ILQG, ReachTask
    from ppl_ige.threads import torch_threads

    t0 = time.perf_counter()
    body = make_body()
    task = ReachTask(site, targets)
    build = time.perf_counter() - t0
    with torch_threads(1), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        w0, c0 = time.perf_counter(), time.process_time()
        plan = ILQG()(body, task)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return {"wall": wall, "cpu": cpu, "build": build, "plan": plan, "body": body,
            "warnings": [str(w.message)[:200] for w in caught], "n": len(targets),
            "iters": int(np.sum(plan.iterations))}


def section_models(args) -> None:
    import numpy as np

    use_tree(REPO)
    _check_tree(REPO)
    with tempfile.TemporaryDirectory() as folder:
        cases = [arm_case(8), pusher_case(folder, 8)]
        if args.humanoid:
            cases.append(humanoid_case(folder, 4))
        reps = max(3, args.model_repeats or args.repeats)
        runs = {c[0]: [] for c in cases}
        print(f"\n== other bodies (new code): {reps} rounds, fresh body per plan, order rotates")
        for r in range(reps):
            for c in cases[r % len(cases):] + cases[: r % len(cases)]:
                res = plan_case(*c[1:])
                runs[c[0]].append(res)
                print(f"   round {r + 1} {c[0]}: wall {res['wall']:.3f} s, {res['iters']} goal-iterations "
                      f"(load {os.getloadavg()[0]:.2f})", flush=True)
        print("\n| body | goals | nx, ndx (nq, nv, nu) | T x frame_skip | wall median (s) | min | "
              "CPU median | iterations | max / mean error (mm) | reached.all() | converged | "
              "ms per goal-iteration | us per step | ms per goal-iteration per 100 steps |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        summary = {}
        for name, res in runs.items():
            walls = [x["wall"] for x in res]
            med = statistics.median(walls)
            last = res[-1]
            plan, body = last["plan"], last["body"]
            per_it = statistics.median(x["wall"] / x["iters"] for x in res) * 1e3
            T = plan.controls.shape[-2]
            us = step_us(body)
            err = 1e3 * np.asarray(plan.final_error)
            summary[name] = per_it
            ndx = getattr(body, "ndx", body.nx)
            print(f"| {name} | {last['n']} | {body.nx}, {ndx} ({body.nq}, {body.nv}, {body.nu}) | "
                  f"{T} x {body.frame_skip} | "
                  f"{med:.3f} | {min(walls):.3f} | {statistics.median(x['cpu'] for x in res):.3f} | "
                  f"{np.asarray(plan.iterations).tolist()} | {err.max():.2f} / {err.mean():.2f} | "
                  f"{bool(np.all(plan.reached))} | {int(np.sum(plan.converged))}/{last['n']} | "
                  f"{per_it:.1f} | "
                  f"{us:.1f} | {per_it / T * 100:.1f} |")
        for name, res in runs.items():
            plan = res[-1]["plan"]
            phases = {k: statistics.median(x["plan"].timing[k] for x in res) for k in plan.timing}
            print(f"   {name} phases (median s): " + ", ".join(f"{k} {v:.3f}" for k, v in phases.items())
                  + f"; body build {statistics.median(x['build'] for x in res) * 1e3:.0f} ms; "
                  f"warnings {res[-1]['warnings']}")
        names = list(summary)
        for other in names[1:]:
            ratio = summary[other] / summary[names[0]]
            print(f"   {other} / {names[0]}: time per goal-iteration x{ratio:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="rounds per section (models: at least 3)")
    ap.add_argument("--old", default=None, help="a checkout of the code before, timed beside this one")
    ap.add_argument("--sections", default="builtin,models", help="comma-separated: builtin, models")
    ap.add_argument("--plans-per-process", type=int, default=2,
                    help="cold plans per fresh process in the builtin section (fresh scene and body each)")
    ap.add_argument("--model-repeats", type=int, default=None,
                    help="rounds of the models section (default --repeats; at least 3)")
    ap.add_argument("--humanoid", action="store_true", help="also plan the humanoid's right arm (models)")
    ap.add_argument("--child", choices=["builtin"], help=argparse.SUPPRESS)
    ap.add_argument("--root", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child_builtin(args.root, args.plans_per_process)
        return 0
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]
    print(f"cpus {os.cpu_count()}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
          f"load average {os.getloadavg()}; {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}")
    if "builtin" in sections:
        section_builtin(args)
    if "models" in sections:
        section_models(args)
    print(f"\nload average at the end {os.getloadavg()}; {time.strftime('%H:%M:%S UTC', time.gmtime())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
