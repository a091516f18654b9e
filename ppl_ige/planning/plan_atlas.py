"""Plans for any target of a table, amortized: iLQG on a grid of targets once, then interpolation.

Continuous goal inference needs a plan per hypothesised target; iLQG costs tens of
milliseconds a plan. A :class:`PlanAtlas` plans the targets of a regular grid over a
rectangle at one height once per scene (batched iLQG, neighbour warm starts) and serves any
target ``g`` inside it by bilinear interpolation of its cell's four corner plans:

    a(g) = Σ_c w_c(g) a_c,     w = the bilinear weights of g in its cell,

for every array ``a`` of the plan (nominal states and controls, feedback gains, the
dynamics' Jacobians along the nominal). Locally optimal plans vary smoothly with the target
over a workspace free of singularities, so the error is second order in the grid spacing.

**Accuracy, and how it is controlled.** The build plans the centre of every cell as well
(the point farthest from the corners) and compares the interpolated plan there with the
fully planned one: the distance of the interpolated nominal's final hand position from the
target (``final_error``) and from the planned one's over the whole path (``path_error``).
While the largest exceeds ``tolerance`` the spacing is halved and the grid planned again (at
most ``max_refinements`` times); the atlas records the errors it met (:attr:`check`).

Saved as the project's own format: one ``.npz`` of arrays and a JSON sidecar of what it was
built from (scene, spacing, planner), never a pickle (:meth:`save`, :meth:`load`).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..handlers.fingerprint import fingerprint
from .default import planner_for
from .plan import Plan
from .tasks import ReachTask

__all__ = ["PlanAtlas", "InterpolatedPlan"]

FORMAT = "ppl_ige.PlanAtlas/1"


def _atlas_index_schema() -> dict:
    """The JSON Schema of an atlas's index file (``.json`` beside the ``.npz`` of arrays)."""
    from ppl_ige.validation.schema_parts import integer, number, obj, one_of_values, text, vector

    return obj(
        {
            "format": one_of_values([FORMAT]),
            "lo": vector(2, number(minimum=-100, maximum=100), "the grid's [x, y] corner"),
            "spacing": vector(2, number(above=0, maximum=10), "the grid's [dx, dy] spacing"),
            "shape": vector(2, integer(1, 10_000, "nodes"), "the grid's [nx, ny] nodes"),
            "height": number(minimum=-100, maximum=100, what="the table's height"),
            "site": text(200, "a site's name"),
            "dt": number(above=0, maximum=10, what="a control step"),
            "check": {"type": "object", "description": "the build's check"},
            "key": text(200, "the atlas's key"),
        },
        required=("format", "lo", "spacing", "shape", "height", "site", "dt", "check", "key"),
        what="a plan atlas index",
    )


ATLAS_INDEX_SCHEMA = _atlas_index_schema()
"""The saved atlas's format tag (the JSON sidecar's ``format``)."""


@dataclass
class InterpolatedPlan:
    """Plans of N targets interpolated from an atlas: ``states`` (N, T+1, nx), ``controls``
    (N, T, nu), ``gains`` (N, T, nu, ndx), ``A`` (N, T, ndx, ndx), ``B`` (N, T, ndx, nu)
    (what :class:`~ppl_ige.distributions.TrajectoryLikelihood` and ``Body.simulate`` read)."""

    states: np.ndarray
    controls: np.ndarray
    gains: np.ndarray
    A: np.ndarray
    B: np.ndarray
    dt: float

    batch_shape = Plan.batch_shape
    horizon = Plan.horizon


@dataclass
class PlanAtlas:
    """Plans on a regular grid of targets ``lo + (i, j) * spacing`` at ``height``.

    :param lo: (2,) the grid's first corner (x, y), metres; ``spacing``: (2,) its steps.
    :param shape: (nx, ny) nodes along x and y.
    :param height: the targets' z.
    :param site: the site that reaches.
    :param arrays: plan arrays by name, each (nx * ny, ...) in node order ``i * ny + j``.
    :param dt: seconds per control step.
    :param check: the build's accuracy check: ``{"final_error_max", "path_error_max",
        "final_error_mean", "centres", "refinements", "build_s"}``.
    :param key: the fingerprint of what it was built from (scene, site, planner).
    """

    lo: np.ndarray
    spacing: np.ndarray
    shape: tuple
    height: float
    site: str
    arrays: dict
    dt: float
    check: dict = field(default_factory=dict)
    key: str = ""

    _ARRAYS = ("states", "controls", "gains", "A", "B")

    # --- construction ---------------------------------------------------------------------------

    @classmethod
    def build(
        cls,
        body,
        lo,
        hi,
        height: float,
        site: str = "hand",
        spacing: float = 0.04,
        tolerance: float = 0.003,
        max_refinements: int = 2,
        planner=None,
        task=None,
        progress: bool = False,
    ) -> "PlanAtlas":
        """Plan the grid over the rectangle ``lo``..``hi`` (x, y) at ``height`` (module docstring).

        :param spacing: the first grid's spacing (m); halved while the check fails.
        :param tolerance: metres: the largest final or path error allowed at a cell centre.
        :param task: a :class:`~ppl_ige.planning.tasks.ReachTask` whose costs to use (its
            targets are replaced); default ``ReachTask(site, ...)``.
        """
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        if lo.shape != (2,) or hi.shape != (2,) or not np.all(hi > lo):
            raise ValueError(f"PlanAtlas.build: needs lo < hi, two coordinates each, got {lo}, {hi}")
        if not (spacing > 0 and tolerance > 0 and max_refinements >= 0):
            raise ValueError("PlanAtlas.build: spacing and tolerance must be > 0, max_refinements >= 0")
        planner = planner_for(body) if planner is None else planner
        base = ReachTask(site, np.zeros((1, 3))) if task is None else task
        t0 = time.perf_counter()
        step = float(spacing)
        for level in range(max_refinements + 1):
            n = np.maximum(np.ceil((hi - lo) / step).astype(int), 1) + 1
            sp = (hi - lo) / (n - 1)
            gx, gy = (lo[k] + sp[k] * np.arange(n[k]) for k in range(2))
            nodes = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
            points = np.concatenate([nodes, np.full((len(nodes), 1), height)], 1)
            plan = planner(body, base.with_targets(points))
            atlas = cls(
                lo,
                sp,
                (int(n[0]), int(n[1])),
                float(height),
                site,
                {k: np.asarray(getattr(plan, k)) for k in cls._ARRAYS},
                float(plan.dt),
            )
            centres = (nodes.reshape(n[0], n[1], 2)[:-1, :-1] + sp / 2).reshape(-1, 2)
            check = atlas._check(body, planner, base, centres)
            check["refinements"] = level
            if check["final_error_max"] <= tolerance and check["path_error_max"] <= tolerance:
                break
        check["build_s"] = time.perf_counter() - t0
        check["tolerance"] = float(tolerance)
        atlas.check = check
        atlas.key = cls.build_key(
            body, site, planner, base, lo, hi, height, spacing, tolerance, max_refinements
        )
        return atlas

    @staticmethod
    def build_key(body, site, planner, task, lo, hi, height, spacing, tolerance, max_refinements) -> str:
        """The fingerprint a saved atlas must match to be loaded for these build arguments."""
        return fingerprint(
            (
                "PlanAtlas",
                body,
                site,
                planner,
                task.cache_key(),
                np.asarray(lo),
                np.asarray(hi),
                float(height),
                float(spacing),
                float(tolerance),
                int(max_refinements),
            )
        )

    def _check(self, body, planner, base, centres) -> dict:
        """Fully plan the cell centres and compare with their interpolated plans."""
        points = self.points(centres)
        full = planner(body, base.with_targets(points))
        interp = self.plan(centres)
        p_full = body.site_positions(np.asarray(full.states).reshape(-1, body.nx), self.site)[:, 0]
        p_int = body.site_positions(interp.states.reshape(-1, body.nx), self.site)[:, 0]
        T1 = interp.states.shape[1]
        p_full, p_int = p_full.reshape(len(centres), T1, 3), p_int.reshape(len(centres), T1, 3)
        final = np.linalg.norm(p_int[:, -1] - points, axis=-1)
        path = np.linalg.norm(p_int - p_full, axis=-1).max(1)
        return {
            "final_error_max": float(final.max()),
            "final_error_mean": float(final.mean()),
            "path_error_max": float(path.max()),
            "centres": int(len(centres)),
        }

    # --- queries --------------------------------------------------------------------------------

    @property
    def n_nodes(self) -> int:
        return int(self.shape[0] * self.shape[1])

    @property
    def hi(self) -> np.ndarray:
        return self.lo + self.spacing * (np.asarray(self.shape) - 1)

    def points(self, xy) -> np.ndarray:
        """Targets (N, 3) of table points ``xy`` (N, 2) at the atlas's height."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return np.concatenate([xy, np.full((len(xy), 1), self.height)], 1)

    def weights(self, xy) -> tuple[np.ndarray, np.ndarray]:
        """The four corner nodes of each point's cell and their bilinear weights.

        :param xy: (N, 2) points inside the rectangle (``ValueError`` outside it).
        :returns: node indices (N, 4) and weights (N, 4), summing to 1.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        u = (xy - self.lo) / self.spacing
        tol = 1e-9
        if np.any(u < -tol) or np.any(u > np.asarray(self.shape) - 1 + tol) or not np.all(np.isfinite(u)):
            bad = xy[np.any((u < -tol) | (u > np.asarray(self.shape) - 1 + tol) | ~np.isfinite(u), 1)][0]
            raise ValueError(
                f"PlanAtlas: target {bad.tolist()} is outside the atlas "
                f"[{self.lo.tolist()}, {self.hi.tolist()}]"
            )
        cell = np.clip(np.floor(u).astype(int), 0, np.asarray(self.shape) - 2)
        f = np.clip(u - cell, 0.0, 1.0)
        ny = self.shape[1]
        i, j = cell[:, 0], cell[:, 1]
        idx = np.stack([i * ny + j, i * ny + j + 1, (i + 1) * ny + j, (i + 1) * ny + j + 1], 1)
        w = np.stack(
            [
                (1 - f[:, 0]) * (1 - f[:, 1]),
                (1 - f[:, 0]) * f[:, 1],
                f[:, 0] * (1 - f[:, 1]),
                f[:, 0] * f[:, 1],
            ],
            1,
        )
        return idx, w

    def blend(self, table: np.ndarray, xy) -> np.ndarray:
        """Any per-node table (n_nodes, ...) interpolated at ``xy`` (N, 2): (N, ...)."""
        idx, w = self.weights(xy)
        return np.einsum("nc,nc...->n...", w, table[idx])

    def plan(self, xy) -> InterpolatedPlan:
        """The interpolated plans of the targets at ``xy`` (N, 2)."""
        idx, w = self.weights(xy)
        arrays = {k: np.einsum("nc,nc...->n...", w, self.arrays[k][idx]) for k in self._ARRAYS}
        return InterpolatedPlan(dt=self.dt, **arrays)

    def node_plan(self) -> InterpolatedPlan:
        """The nodes' own plans as one batched plan-like object (n_nodes,)."""
        return InterpolatedPlan(dt=self.dt, **self.arrays)

    # --- files ------------------------------------------------------------------------------------

    def save(self, path) -> Path:
        """Write ``path`` (.npz, the arrays) and ``path``.json (the rest); returns the .npz path."""
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, **self.arrays)
        meta = {
            "format": FORMAT,
            "lo": self.lo.tolist(),
            "spacing": self.spacing.tolist(),
            "shape": list(self.shape),
            "height": self.height,
            "site": self.site,
            "dt": self.dt,
            "check": self.check,
            "key": self.key,
        }
        path.with_suffix(".json").write_text(json.dumps(meta, indent=1))
        return path

    @classmethod
    def load(cls, path, key: str | None = None) -> "PlanAtlas":
        """Read an atlas :meth:`save` wrote; with ``key``, refuse one built from anything else.

        :raises ValueError: a missing or foreign file, or a key that does not match.
        """
        from ppl_ige.validation import read_json_file

        path = Path(path).with_suffix(".npz")
        meta = read_json_file(path.with_suffix(".json"), ATLAS_INDEX_SCHEMA, "plan atlas index")
        if key is not None and meta.get("key") != key:
            raise ValueError(f"PlanAtlas.load: {path} was built from another scene or planner")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in cls._ARRAYS}
        except (OSError, KeyError, ValueError) as e:
            raise ValueError(f"PlanAtlas.load: cannot read {path}: {e}") from None
        n = int(np.prod(meta["shape"]))
        bad = [k for k, a in arrays.items() if a.shape[:1] != (n,) or not np.isfinite(a).all()]
        if bad:
            raise ValueError(f"PlanAtlas.load: {path}: arrays {bad} are not {n} finite node plans")
        return cls(
            np.asarray(meta["lo"]),
            np.asarray(meta["spacing"]),
            tuple(meta["shape"]),
            float(meta["height"]),
            str(meta["site"]),
            arrays,
            float(meta["dt"]),
            dict(meta["check"]),
            str(meta["key"]),
        )

    @classmethod
    def cached(cls, directory, body, lo, hi, height, site="hand", progress=False, **options) -> "PlanAtlas":
        """The atlas of these arguments from ``directory`` if built before, else built and saved there."""
        planner = options.get("planner") or planner_for(body)
        task = options.get("task") or ReachTask(site, np.zeros((1, 3)))
        args = {
            k: options.get(k, d) for k, d in (("spacing", 0.04), ("tolerance", 0.003), ("max_refinements", 2))
        }
        key = cls.build_key(
            body,
            site,
            planner,
            task,
            lo,
            hi,
            height,
            args["spacing"],
            args["tolerance"],
            args["max_refinements"],
        )
        path = Path(directory) / f"atlas-{key[:20]}.npz"
        if path.exists():
            try:
                return cls.load(path, key)
            except ValueError:
                pass
        atlas = cls.build(body, lo, hi, height, site, planner=planner, task=task, progress=progress, **args)
        atlas.save(path)
        return atlas
