"""Experiment 1's posterior predictions at many betas at once, exact and differentiable in beta.

The observer's posterior (:func:`~..trucks.model.forward_filter`, Baker et al. 2017, Fig. 6)
depends on beta only through the action likelihood

    p(a_t | b, d, β) = Σ_{a ∈ F_t} exp(β Δ_a(c_t, b, d)) / Σ_a exp(β Δ_a(c_t, b, d)),
    Δ_a = Q_b(c_t, a; d) - max_a' Q_b(c_t, a'; d),

with Q_b the plan's Q interpolated at the agent's belief b (fixed: value iteration does not
see beta) and F_t the actions that look like the observed one (a move into a wall looks like
staying). Everything else, the belief transitions along the path and the sparse set of
(belief_t, belief_1) pairs the forward algorithm carries, is the same at every beta.
:class:`TruckPredictor` therefore computes, once, the gaps Δ at every distinct (layout, cell,
belief) the 78 paths visit (1,933 rows of 6 x 343, against 27,636 (step, belief) rows of the
paths) and the forward algorithm's pairs and transitions, and then, for K betas, only the
observed action's probability per row and the forward pass of all scenarios together, step by
step. The derivative d/dβ is carried through the same pass (forward mode by hand:
dp/dβ = p (E_F[Δ] - E[Δ]), then the product rule through each step's transition and
normalization), so one call gives the predictions and their slopes at every beta; torch's
autograd also runs through :meth:`TruckPredictor.predict`.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

import ppl_ige as ige
from ppl_ige.agents import GridBeliefAgent, _observed_action_table

from ..lesions import lesion
from ..trucks.model import FoodTruckScene, plan_food_trucks
from ..trucks.world import Scenario

__all__ = ["TruckPredictor", "QUANTITIES_EXP1"]

QUANTITIES_EXP1 = ("desire", "belief")
"""What people rated in Experiment 1: 3 desire levels (K, L, M; 1..7) and 3 initial-belief
probabilities (L, M, nothing)."""

CHUNK_ELEMENTS = 1_000_000
"""The most values (pairs x betas x desires) one forward step holds at once."""

GAP_FLOOR = -1e6
"""Gaps below this (an impossible action's -inf) are clipped to it: exp(β Δ) is 0 at any beta
the fits use, and Δ exp(β Δ) stays 0 rather than NaN."""


@dataclass
class _Step:
    """One step of the forward pass over all scenarios still moving (global pair indices)."""

    scenario: torch.Tensor      # (P,) which scenario each pair belongs to (index into the S scenarios)
    key: torch.Tensor           # (P,) the emission row of each pair
    start: torch.Tensor         # (P,) support index of belief_1
    src: torch.Tensor           # (E,) edges from the previous step's pairs ...
    dst: torch.Tensor           # (E,) ... to this step's pairs
    weight: torch.Tensor        # (E,) belief transition probability (t = 0: the prior of belief_1)
    ending: torch.Tensor        # (P,) bool: the pair's scenario ends at this step


class TruckPredictor:
    """Posterior mean desires and initial beliefs of Experiment 1's observer, for any betas.

    :param scene: the scene (:meth:`~..trucks.model.FoodTruckScene.from_data`).
    :param scenarios: the paths, S of them (each with at least one move).
    :param model: "btom", "true-belief" or "no-cost" (the lesion runs while the plan and the
        belief transitions are computed, so they are the lesioned model's).
    :param store: a plan cache store (``ige.handlers.cache(store=...)``) shared across calls.
    """

    quantities = QUANTITIES_EXP1
    n_options = {"desire": 3, "belief": 3}

    def __init__(self, scene: FoodTruckScene, scenarios: list[Scenario], model: str = "btom",
                 store: dict | None = None):
        if not scenarios:
            raise ValueError("TruckPredictor needs at least one scenario")
        if any(len(s.actions) == 0 for s in scenarios):
            raise ValueError("every scenario needs at least one move")
        self.scene, self.scenarios, self.model = scene, list(scenarios), model
        with ige.handlers.cache(store=store), lesion(model, 1):
            plan = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
            self._build(plan)

    def _build(self, plan) -> None:
        scene = self.scene
        D, B = scene.n_desires, len(scene.support)
        rows, keys, steps = {}, {}, []
        for si, s in enumerate(self.scenarios):
            agent = GridBeliefAgent(plan, s.layout, torch.arange(D), scene.support, 1.0)
            T = len(s.actions)
            cells = torch.tensor(s.cells[:T])
            with torch.no_grad():
                trans = ige.update_belief(agent, torch.arange(B), cells[:, None], s.world).probs   # (T, B, B)
            looks = _observed_action_table(plan.next_cell[s.layout], plan.stay_action)    # (W, C, A, A)
            for t in range(T):
                if t == 0:
                    p1 = scene.belief0_prior @ trans[0, : scene.support.n_initial]
                    state = p1.nonzero()[:, 0]
                    start, src, dst, w = state.clone(), None, None, p1[state] / D
                else:
                    pair, nxt = trans[t][state].nonzero(as_tuple=True)
                    uniq, inv = torch.unique(nxt * B + start[pair], return_inverse=True)
                    src, dst, w = pair, inv, trans[t, state[pair], nxt]
                    state, start = uniq // B, uniq % B
                mask = looks[s.world, s.cells[t], :, s.actions[t]] > 0
                pattern = tuple(mask.tolist())
                key = []
                for b in state.tolist():
                    row = rows.setdefault((s.layout, s.cells[t], b), len(rows))
                    key.append(keys.setdefault((row, pattern), len(keys)))
                if len(steps) <= t:
                    steps.append([])
                steps[t].append((si, torch.tensor(key), start, src, dst, w, t == T - 1))
        self._rows, self._keys = rows, keys
        self._gaps = self._gap_table(plan, rows)                                     # (U, A, D)
        key_list = list(keys)
        self._key_row = torch.tensor([k[0] for k in key_list])
        self._key_mask = torch.tensor([k[1] for k in key_list], dtype=torch.float64)   # (E, A)
        self._steps, offsets = [], None
        for parts in steps:
            step, offsets = self._merge(parts, offsets)
            self._steps.append(step)
        self._levels = scene.task.desire_levels.double()                                 # (D, 3)
        self._points = scene.support.points                                              # (B, 3)

    @staticmethod
    def _merge(parts, previous: dict | None) -> tuple[_Step, dict]:
        """Concatenate the scenarios' pairs at one step into global indices.

        :param previous: scenario -> offset of its pairs at the step before (None at t = 0).
        :returns: the step and this step's offsets.
        """
        offsets, total = {}, 0
        for si, key, *_ in parts:
            offsets[si] = total
            total += len(key)
        cat = lambda i: torch.cat([p[i] for p in parts])
        src = dst = None
        if previous is not None:
            src = torch.cat([p[3] + previous[p[0]] for p in parts])
            dst = torch.cat([p[4] + offsets[p[0]] for p in parts])
        step = _Step(scenario=torch.cat([torch.full((len(p[1]),), p[0]) for p in parts]), key=cat(1),
                     start=cat(2), src=src, dst=dst, weight=cat(5),
                     ending=torch.cat([torch.full((len(p[1]),), p[6]) for p in parts]))
        return step, offsets

    def _gap_table(self, plan, rows: dict) -> torch.Tensor:
        """Δ = Q_b - max_a Q_b at every distinct (layout, cell, belief), (U, A, D) float64."""
        out = torch.empty(len(rows), plan.q.shape[-1], self.scene.n_desires, dtype=torch.float64)
        by_cell: dict = {}
        for (layout, cell, b), u in rows.items():
            by_cell.setdefault((layout, cell), []).append((b, u))
        for (layout, cell), items in by_cell.items():
            q = plan.q_by_cell[layout][cell].double()                                 # (G, A, D)
            beliefs = torch.tensor([b for b, _ in items])
            weights = self.scene.support.interpolation[beliefs]                       # (N, G)
            table = torch.einsum("ng,gad->nad", weights, q)
            out[torch.tensor([u for _, u in items])] = table - table.amax(1, keepdim=True)
        return out.clamp(min=GAP_FLOOR)

    @property
    def n_scenarios(self) -> int:
        return len(self.scenarios)

    def _emissions(self, betas: torch.Tensor, slopes: bool):
        """p(observed | row, d, β) for every emission row, (E, K, D), and dp/dβ (or None).

        exp(β Δ) is taken once per distinct (layout, cell, belief) row and beta; each emission
        row sums the actions that look like its observed one (one sparse sum)."""
        A, D = self._gaps.shape[1:]
        flat = self._gaps.reshape(-1, D)
        key, row_action = self._key_mask.nonzero(as_tuple=True)
        row_action = self._key_row[key] * A + row_action
        n_keys = len(self._key_row)
        p_all, dp_all = [], []
        for beta in betas:
            e = torch.exp(beta * flat)                                                # (U A, D)
            den = e.reshape(-1, A, D).sum(1).index_select(0, self._key_row)            # (E, D)
            num = torch.zeros(n_keys, D, dtype=e.dtype).index_add_(0, key, e.index_select(0, row_action))
            p_all.append(num / den)
            if slopes:
                eg = e * flat
                dnum = torch.zeros(n_keys, D, dtype=e.dtype).index_add_(0, key,
                                                                       eg.index_select(0, row_action))
                dden = eg.reshape(-1, A, D).sum(1).index_select(0, self._key_row)
                dp_all.append((dnum - p_all[-1] * dden) / den)
        return torch.stack(p_all, 1), (torch.stack(dp_all, 1) if slopes else None)

    def _forward(self, betas: torch.Tensor, slopes: bool):
        """:meth:`_forward_chunk` over chunks of the betas small enough that one step's values
        stay a few MB (larger tensors cost more in page faults than the work they batch)."""
        width = len(self._steps[0].key) * self.scene.n_desires
        chunk = max(1, CHUNK_ELEMENTS // width)
        parts = [self._forward_chunk(betas[i:i + chunk], slopes) for i in range(0, len(betas), chunk)]
        join = lambda ds: {q: torch.cat([d[q] for d in ds]) for q in self.quantities}
        return (join([p[0] for p in parts]), join([p[1] for p in parts]) if slopes else None,
                torch.cat([p[2] for p in parts]))

    def _forward_chunk(self, betas: torch.Tensor, slopes: bool):
        """The forward algorithm of every scenario at K betas (module docstring); values are
        (pairs, K, D), normalized per scenario at every step."""
        K, S = len(betas), self.n_scenarios
        p, dp = self._emissions(betas, slopes)
        out = {q: torch.zeros(S, K, 3, dtype=torch.float64) for q in self.quantities}
        d_out = {q: torch.zeros(S, K, 3, dtype=torch.float64) for q in self.quantities} if slopes else None
        log_z = torch.zeros(S, K, dtype=torch.float64)
        v = dv = None
        for t, st in enumerate(self._steps):
            pe = p.index_select(0, st.key)
            if t == 0:
                raw = pe * st.weight[:, None, None]
                draw = dp.index_select(0, st.key) * st.weight[:, None, None] if slopes else None
            else:
                m = _propagate(v, st)
                raw = m * pe
                if slopes:
                    draw = _propagate(dv, st) * pe + m * dp.index_select(0, st.key)
            z = torch.zeros(S, K, dtype=raw.dtype).index_add_(0, st.scenario, raw.sum(2))
            log_z = log_z + torch.where(z > 0, z, torch.ones_like(z)).log()
            zp = z.index_select(0, st.scenario)[:, :, None]
            v = raw / zp
            if slopes:
                dz = torch.zeros(S, K, dtype=raw.dtype).index_add_(0, st.scenario, draw.sum(2))
                dv = (draw - v * dz.index_select(0, st.scenario)[:, :, None]) / zp
            if bool(st.ending.any()):
                self._read_out(out, v, st)
                if slopes:
                    self._read_out(d_out, dv, st)
        flip = lambda d: {q: x.transpose(0, 1) for q, x in d.items()}
        return flip(out), (flip(d_out) if slopes else None), log_z.T

    def _read_out(self, out: dict, v: torch.Tensor, st: _Step) -> None:
        """Add the posterior means of the scenarios ending at this step into ``out`` (S, K, 3)."""
        idx = st.ending.nonzero()[:, 0]
        vv = v.index_select(0, idx)                                                    # (P', K, D)
        scen = st.scenario[idx]
        out["desire"].index_add_(0, scen, vv @ self._levels)
        out["belief"].index_add_(0, scen, vv.sum(2)[..., None] * self._points[st.start[idx]][:, None, :])

    def predict(self, betas) -> dict:
        """The posterior means after each whole path.

        :param betas: (K,) betas > 0 (a tensor that requires grad gives autograd's gradient).
        :returns: ``{"desire": (K, S, 3) mean levels 1..7 of K, L, M; "belief": (K, S, 3) mean
            initial belief in L, M, nothing}``, scenarios in the order given.
        """
        out, _, _ = self._forward(_betas(betas), slopes=False)
        return out

    def predict_with_slopes(self, betas) -> tuple[dict, dict]:
        """:meth:`predict` and its derivative with respect to beta, both quantity -> (K, S, 3)."""
        out, d_out, _ = self._forward(_betas(betas), slopes=True)
        return out, d_out

    def log_evidence(self, betas) -> torch.Tensor:
        """log p(every move of each path | β), (K, S)."""
        return self._forward(_betas(betas), slopes=False)[2]


def _propagate(v: torch.Tensor, st: _Step) -> torch.Tensor:
    """Σ over edges into each pair: (P_prev, K, D) -> (P, K, D)."""
    moved = v.index_select(0, st.src) * st.weight[:, None, None]
    return torch.zeros((len(st.key),) + v.shape[1:], dtype=v.dtype).index_add_(0, st.dst, moved)


def _betas(betas) -> torch.Tensor:
    b = torch.as_tensor(betas, dtype=torch.float64).reshape(-1)
    if b.numel() == 0 or not bool(torch.isfinite(b).all() & (b > 0).all()):
        raise ValueError(f"betas must be finite and > 0, got {b.tolist()}")
    return b
