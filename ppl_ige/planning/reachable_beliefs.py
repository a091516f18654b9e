"""Exact belief-space value iteration for POMDPs with deterministic percepts.

The POMDP is a "mixed observability" one (Ong et al. 2010, the MOMDPs that SARSOP/APPL
solve): a fully observed state ``s`` (the agent's cell), a hidden world ``w`` fixed for the
whole episode, deterministic transitions ``s' = next_state[s, a, w]`` and deterministic
percepts ``o = percept[s', w]`` received on arrival in ``s'``. Bayes' rule then only ever
multiplies the prior by indicators,

    b_t(w)  ∝  b_0(w) · Π_{τ ≤ t} 1[percept[s_τ, w] = o_τ],

so every belief the agent can hold is its prior restricted to a set of worlds consistent
with what it has seen, and each prior reaches only a small finite set of beliefs. Those sets
are enumerated (:func:`reachable_beliefs`), and value iteration runs exactly over the finite
product (reachable belief × state) (:func:`reachable_belief_value_iteration`):

    Q(b, s, a) = Σ_w b(w) [ r(s, a, w) + γ V(b'_{s,a,w}, s'_{s,a,w}) ],   V(b, s) = max_a Q(b, s, a),

with b'_{s,a,w} the belief after arriving in s' = next_state[s, a, w] and perceiving
percept[s', w]. Baker, Jara-Ettinger, Saxe & Tenenbaum (2017, Experiment 2) solved the
same POMDPs approximately with a point-based solver and scored actions with the one-step
lookahead above, softmax(β Q); this module gives the exact Q.

World-dependent transitions are allowed only where the percept at the current state
already reveals them (eating succeeds only at a cart the agent sees is open), so that the
transition itself carries no information beyond the percepts; :func:`reachable_beliefs`
checks this.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

__all__ = [
    "DeterministicPOMDP",
    "BeliefSet",
    "BeliefSpacePlan",
    "reachable_beliefs",
    "reachable_belief_value_iteration",
    "mask_code",
    "reachable_belief_planner",
]


@dataclass(frozen=True)
class DeterministicPOMDP:
    """A POMDP with observed state, hidden constant world and deterministic percepts: a
    :class:`~ppl_ige.protocols.POMDP` (``percept_probs`` is its percepts as point masses).

    :param next_state: (S, A, W) long, the state after action a in state s in world w.
    :param percept: (S, W) long in 0..O-1, what the agent perceives on arriving in s in world w.
    :param reward: (S, A, W) float, reward of taking a in s in world w (costs are negative).
    :param terminal: (S,) bool, absorbing states with value 0.
    :param discount: γ in (0, 1].
    """

    next_state: torch.Tensor
    percept: torch.Tensor
    reward: torch.Tensor
    terminal: torch.Tensor
    discount: float

    @property
    def num_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def num_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def num_worlds(self) -> int:
        return self.next_state.shape[2]

    @property
    def num_percepts(self) -> int:
        return int(self.percept.max()) + 1

    @property
    def percept_probs(self) -> torch.Tensor:
        """(S, W, O) float64: P(o | arriving in s, world w), one-hot (the percepts are deterministic)."""
        return torch.nn.functional.one_hot(self.percept.long(), self.num_percepts).double()

    def validate(self) -> None:
        """Raise ``ValueError`` on inconsistent shapes, out-of-range indices, or a
        world-dependent transition that the current percept does not reveal."""
        S, A, W = self.next_state.shape
        if self.percept.shape != (S, W):
            raise ValueError(f"percept must have shape (S, W) = {(S, W)}, got {tuple(self.percept.shape)}")
        if self.reward.shape != (S, A, W):
            raise ValueError(f"reward must have shape (S, A, W) = {(S, A, W)}, "
                             f"got {tuple(self.reward.shape)}")
        if self.terminal.shape != (S,):
            raise ValueError(f"terminal must have shape (S,) = {(S,)}, got {tuple(self.terminal.shape)}")
        if int(self.next_state.min()) < 0 or int(self.next_state.max()) >= S:
            raise ValueError("next_state holds a state index outside 0..S-1")
        if int(self.percept.min()) < 0:
            raise ValueError("percept holds a negative index")
        if not 0.0 < float(self.discount) <= 1.0:
            raise ValueError(f"discount must lie in (0, 1], got {self.discount}")
        same_percept = self.percept[:, :, None] == self.percept[:, None, :]           # (S, W, W)
        same_next = self.next_state[:, :, :, None] == self.next_state[:, :, None, :]  # (S, A, W, W)
        if not bool((same_next | ~same_percept[:, None]).all()):
            raise ValueError(
                "a transition depends on the world in a way the percept at the current state does not "
                "reveal; this planner needs transitions that carry no information beyond the percepts"
            )


@dataclass
class BeliefSet:
    """The beliefs reachable from a set of priors, with their successor table.

    :param beliefs: (B, W) float64, each belief a prior restricted to ``masks`` and normalised.
    :param masks: (B, W) bool, the worlds consistent with what was perceived (within the prior's support).
    :param prior_index: (B,) long, the prior each belief descends from.
    :param initial: (K,) long, the index of each prior itself (nothing perceived yet).
    :param successor: (B, S, O) long, the belief after perceiving o on arriving in s; where o
        is impossible under the belief, the belief itself (a placeholder with probability 0).
    """

    beliefs: torch.Tensor
    masks: torch.Tensor
    prior_index: torch.Tensor
    initial: torch.Tensor
    successor: torch.Tensor

    def __len__(self) -> int:
        return self.beliefs.shape[0]

    @property
    def codes(self) -> torch.Tensor:
        """(B,) int64, each mask as a bit set (bit w set when world w is consistent)."""
        return mask_code(self.masks)

    def index_of(self, prior: int, mask) -> int:
        """The index of prior ``prior`` restricted to the worlds of ``mask`` (bool (W,));
        ``KeyError`` if that belief is not reachable."""
        found = int(self.find(torch.tensor(prior), mask_code(torch.as_tensor(mask, dtype=torch.bool))))
        if found < 0:
            raise KeyError(f"no reachable belief of prior {prior} with that world set")
        return found

    def find(self, prior: torch.Tensor, code: torch.Tensor) -> torch.Tensor:
        """Indices of the beliefs (prior, world set ``code`` ∩ the prior's support), -1 where
        unreachable or empty; broadcasts over the shapes of ``prior`` and ``code``."""
        prior, code = torch.broadcast_tensors(torch.as_tensor(prior), torch.as_tensor(code))
        code = code & self.codes[self.initial[prior]]
        keys = _keys(self.prior_index, self.codes, self.masks.shape[1])
        order = keys.argsort()
        wanted = _keys(prior, code, self.masks.shape[1])
        pos = torch.searchsorted(keys[order], wanted).clamp(max=len(keys) - 1)
        found = order[pos]
        return torch.where((keys[found] == wanted) & (code != 0), found, torch.full_like(found, -1))


def mask_code(masks: torch.Tensor) -> torch.Tensor:
    """Bool (..., W) -> int64 (...,) bit sets (W ≤ 62)."""
    W = masks.shape[-1]
    if W > 62:
        raise ValueError(f"at most 62 worlds are supported, got {W}")
    return (masks.long() << torch.arange(W)).sum(-1)


def _keys(prior: torch.Tensor, code: torch.Tensor, W: int) -> torch.Tensor:
    return (prior.long() << W) | code


def reachable_beliefs(pomdp: DeterministicPOMDP, priors: torch.Tensor) -> BeliefSet:
    """Enumerate the beliefs reachable from each prior (a closure under perceiving).

    A belief is (prior, world set); perceiving o in state s keeps the worlds w with
    percept[s, w] = o. Starting from each prior's support, the world sets are closed under
    intersection with every percept's world set until nothing new appears. Every state is
    treated as visitable, so the set may hold a few beliefs no path reaches (harmless: value
    iteration values them too).

    :param priors: (K, W) nonnegative, each row summing to 1 (W + log2 K ≤ 62).
    :returns: :class:`BeliefSet` with B beliefs, B ≤ K · (number of distinct world sets).
    """
    pomdp.validate()
    priors = torch.as_tensor(priors, dtype=torch.float64)
    W = pomdp.num_worlds
    if priors.dim() != 2 or priors.shape[1] != W:
        raise ValueError(f"priors must have shape (K, {W}), got {tuple(priors.shape)}")
    ones = torch.ones(len(priors), dtype=torch.float64)
    if bool((priors < 0).any()) or not torch.allclose(priors.sum(-1), ones, atol=1e-6):
        raise ValueError("each prior must be a probability vector over the worlds")
    O = pomdp.num_percepts
    percept_codes = mask_code(pomdp.percept[:, None, :] == torch.arange(O)[None, :, None])   # (S, O)
    views = percept_codes[percept_codes != 0].unique()

    K = len(priors)
    if W + K.bit_length() > 62:
        raise ValueError(f"{K} priors over {W} worlds do not fit the 63-bit belief keys "
                         "(need W + log2 K ≤ 62)")
    start = mask_code(priors > 0)
    prior_of, codes = torch.arange(K), start
    while True:
        grown_prior = torch.cat([prior_of, prior_of[:, None].expand(-1, len(views)).flatten()])
        grown_code = torch.cat([codes, (codes[:, None] & views[None, :]).flatten()])
        keep = grown_code != 0
        keys = torch.unique(_keys(grown_prior[keep], grown_code[keep], W))
        if len(keys) == len(codes):
            break
        prior_of, codes = keys >> W, keys & ((1 << W) - 1)
    is_start = codes == start[prior_of]                      # the priors first, in order, then the rest
    order = torch.cat([torch.nonzero(is_start).flatten()[prior_of[is_start].argsort()],
                       torch.nonzero(~is_start).flatten()])
    prior_of, codes = prior_of[order], codes[order]
    masks = ((codes[:, None] >> torch.arange(W)) & 1).bool()
    beliefs = priors[prior_of] * masks
    beliefs = beliefs / beliefs.sum(-1, keepdim=True)
    partial = BeliefSet(beliefs=beliefs, masks=masks, prior_index=prior_of, initial=torch.arange(K),
                        successor=torch.empty(0, dtype=torch.long))
    nxt = partial.find(prior_of[:, None, None], codes[:, None, None] & percept_codes[None])     # (B, S, O)
    partial.successor = torch.where(nxt >= 0, nxt, torch.arange(len(codes))[:, None, None])
    return partial


@dataclass
class BeliefSpacePlan:
    """The solution of value iteration over (reachable belief, state).

    :param beliefs: the :class:`BeliefSet` solved over.
    :param values: (B, S) float64, V(b, s).
    :param q: (B, S, A) float64, Q(b, s, a) = one-step lookahead from V.
    :param next_belief: (B, S, A, W) long, the belief after taking a in s in world w.
    :param iterations: sweeps until the largest change was at most ``tol``.
    :param residual: the largest change of the last sweep.
    """

    beliefs: BeliefSet
    values: torch.Tensor
    q: torch.Tensor
    next_belief: torch.Tensor
    iterations: int
    residual: float

    def action_logits(self, beta: float, belief: torch.Tensor, state) -> torch.Tensor:
        """Boltzmann log-policy log softmax(β Q(b, s, ·)), shape belief.shape ⊕ state.shape + (A,)."""
        return torch.log_softmax(beta * self.q[belief, state], -1)


def reachable_belief_value_iteration(pomdp: DeterministicPOMDP, beliefs: BeliefSet, *, tol: float = 1e-9,
                                     max_iterations: int = 100_000) -> BeliefSpacePlan:
    """Value iteration over the finite set (reachable belief × state).

    Beliefs from different priors that are the same vector (a point mass, or two priors that
    agree on the remaining worlds) share one value, so the sweeps run over the distinct
    vectors only, and over the worlds in each one's support. The iteration starts from the pessimistic bound
    V_0 = min(r_min, 0) / (1 - γ) (0 in terminal states), so the iterates rise monotonically
    to V*; when every optimal policy ends within N steps (as when each step costs something),
    V_N = V* exactly and the sweep after it changes nothing.

    :param pomdp: the POMDP.
    :param beliefs: the beliefs to solve over (:func:`reachable_beliefs`).
    :param tol: stop when no value changes by more than this in a sweep.
    :param max_iterations: the most sweeps.
    :returns: :class:`BeliefSpacePlan`, Q of shape (B, S, A), the action axis last.
    :raises RuntimeError: if not converged in ``max_iterations`` sweeps.
    """
    gamma = float(pomdp.discount)
    ns = pomdp.next_state                                             # (S, A, W)
    S, A, W = ns.shape
    arrival_percept = pomdp.percept.gather(0, ns.reshape(S * A, W)).reshape(S, A, W)
    next_belief = beliefs.successor[:, ns, arrival_percept]           # (B, S, A, W)
    distinct, inverse = torch.unique(beliefs.beliefs, dim=0, return_inverse=True)
    U = len(distinct)
    representative = torch.empty(U, dtype=torch.long).scatter_(0, inverse, torch.arange(len(inverse)))
    u, w = distinct.nonzero(as_tuple=True)                   # the N (belief, world) pairs in support
    arrival = ns[:, :, w].permute(2, 0, 1)                    # (N, S, A)
    flat_next = inverse[next_belief[representative[u], :, :, w]] * S + arrival   # (N, S, A) into V.flatten()
    weight = distinct[u, w][:, None, None]                    # (N, 1, 1)
    expected_reward = torch.einsum("uw,saw->usa", distinct, pomdp.reward.to(torch.float64))
    live = ~pomdp.terminal
    r_min = float(pomdp.reward[live].min()) if bool(live.any()) else 0.0
    if gamma < 1.0:
        floor = min(r_min, 0.0) / (1.0 - gamma)
    elif r_min < 0:
        floor = r_min * max_iterations
    else:
        floor = 0.0
    values = torch.full((U, S), floor, dtype=torch.float64)
    values[:, pomdp.terminal] = 0.0
    residual = float("inf")
    support_sizes = torch.bincount(u, minlength=U)           # u is sorted: pairs come grouped by belief

    def backup(values):
        future = (gamma * weight) * values.flatten()[flat_next]
        return expected_reward + torch.segment_reduce(future, "sum", lengths=support_sizes, axis=0)

    for it in range(1, max_iterations + 1):
        q = backup(values)
        new = torch.where(live, q.max(-1).values, torch.zeros((), dtype=torch.float64))
        residual = float((new - values).abs().max())
        values = new
        if residual <= tol:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in {max_iterations} sweeps "
                           f"(residual {residual:g})")
    q = backup(values)
    return BeliefSpacePlan(beliefs=beliefs, values=values[inverse], q=q[inverse], next_belief=next_belief,
                           iterations=it, residual=residual)


def reachable_belief_planner(body, task, *, tol: float = 1e-9,
                             max_iterations: int = 100_000) -> BeliefSpacePlan:
    """The planner for :func:`ppl_ige.plan`: the reachable beliefs of the task's priors, then
    :func:`reachable_belief_value_iteration` over them.

    :param body: has ``pomdp(task)``, the :class:`DeterministicPOMDP`.
    :param task: has ``priors``, (K, W) the agent's candidate priors.
    :param tol: see :func:`reachable_belief_value_iteration`.
    :param max_iterations: see :func:`reachable_belief_value_iteration`.
    """
    pomdp = body.pomdp(task)
    beliefs = reachable_beliefs(pomdp, task.priors)
    return reachable_belief_value_iteration(pomdp, beliefs, tol=tol, max_iterations=max_iterations)
