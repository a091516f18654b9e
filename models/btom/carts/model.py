"""The food-cart agent and its observer (Baker, Jara-Ettinger, Saxe & Tenenbaum 2017, Experiment 2).

An observer, uniform over the agent's candidate priors k and the worlds w, watches its
moves and infers the arrangement of the carts (6 rated arrangements):

    P(k, w | a_{0:T}) ∝ P(k) P(w) Π_t softmax(β Q(b_t(k, w), s_t))[a_t],

where b_t(k, w) is prior k conditioned on the carts the agent has seen along the path in
world w (deterministic: the observer knows what the agent saw once it fixes w), and Q is the
exact belief-space value (:mod:`ppl_ige.planning.reachable_beliefs`; the authors used a
point-based solver and the same one-step lookahead).

:func:`observer` is that program over two latents, ``agent_prior`` and ``world``, observing
one action per step with ``ige.act``; the agent's belief chain goes through
``ige.update_belief`` and its Q table through ``ige.plan``, so the lesions (:mod:`.lesions`)
are handlers on the same program: TrueBelief replaces ``update_belief`` by
:func:`true_belief_transition`, NoCost replaces ``plan`` by :func:`no_cost_planner`.
"""

from __future__ import annotations

import dataclasses
from functools import cached_property

import pyro
import pyro.distributions as dist
import torch

import ppl_ige as ige
from ppl_ige.planning.reachable_beliefs import BeliefSpacePlan, reachable_belief_planner

from .world import CartScenario, CartScene, CartTask, CartWorld

__all__ = ["CartAgent", "observer", "arrangement_probs", "true_belief_transition", "no_cost_planner"]


class CartAgent:
    """The agent as the observer models it: a plan (Q over reachable belief x state), a
    softmax temperature β, and its belief transitions. Beliefs are indices into
    ``plan.beliefs`` (integer tensors that broadcast over enumeration dimensions). It is an
    :class:`~ppl_ige.protocols.Agent`, as the food trucks' :class:`~ppl_ige.agents.GridBeliefAgent`
    is, and its POMDP (:meth:`.world.CartWorld.pomdp`) a :class:`~ppl_ige.protocols.POMDP`.

    :param scene: the scene (its world and prior groups).
    :param plan: the solved belief-space plan.
    :param beta: the softmax inverse temperature (> 0).
    """

    def __init__(self, scene: CartScene, plan: BeliefSpacePlan, beta: float):
        self.scene, self.plan, self.beta = scene, plan, float(beta)

    def policy(self, belief: torch.Tensor, state: int, world=None) -> dist.Categorical:
        """Boltzmann policy softmax(β Q(b, s, ·)) over the 6 actions.

        :param world: ignored: the agent acts on its belief alone, and the observer sees the
            action it chose (the data label intended actions; none is read as another), so the
            world changes nothing here.
        :returns: batch shape = belief.shape.
        """
        return dist.Categorical(logits=self.beta * self.plan.q[belief, state])

    def percept_distribution(self, state: int, world: torch.Tensor) -> dist.Delta:
        """What the agent sees in ``state``: a point mass on one of
        :data:`~.carts.world.PERCEPT_LABELS`, batch shape = world.shape."""
        return dist.Delta(self.scene.world.percept[state][world])

    def belief_transition(self, belief: torch.Tensor, state: int, world: torch.Tensor) -> dist.Delta:
        """The belief after arriving in ``state`` in ``world``: a point mass (percepts are
        deterministic), batch shape = broadcast(belief, world)."""
        percept = ige.perceive(self, state, world).sample()
        return dist.Delta(self.plan.beliefs.successor[belief, state, percept])

    @cached_property
    def _true_belief_table(self) -> torch.Tensor:
        """(B, W) long: the belief index of (TrueBelief prior of w's arrangement, the same
        world set as belief b), in b's variant (test or training)."""
        scene, beliefs = self.scene, self.plan.beliefs
        B, W = beliefs.masks.shape
        is_train = torch.zeros(len(beliefs.initial), dtype=torch.bool)
        for group in ("train", "true-train"):
            is_train[scene.prior_rows(group)] = True
        train = is_train[beliefs.prior_index]                                      # (B,)
        arrangement = scene.world.arrangement                                      # (W,)
        true_prior = torch.where(train[:, None], scene.prior_rows("true-train")[arrangement][None, :],
                                 scene.prior_rows("true-test")[arrangement][None, :])   # (B, W)
        found = beliefs.find(true_prior, beliefs.codes[:, None].expand(B, W))
        return torch.where(found >= 0, found, beliefs.initial[true_prior])

    def true_belief_of(self, belief: torch.Tensor, world: torch.Tensor) -> torch.Tensor:
        """The TrueBelief counterpart of ``belief``: the same percepts, but starting from the
        TrueBelief prior of ``world``'s arrangement (test or training variant, as ``belief``).
        The table is built once per agent (an agent lives for one run of the program)."""
        return self._true_belief_table[belief, world]


def true_belief_transition(agent: CartAgent, belief, state, world, **options) -> dist.Delta:
    """TrueBelief's ``update_belief``: the agent starts from the true arrangement's prior
    (uniform over that arrangement's 4 open/closed variants, or its all-open world in training)."""
    return agent.belief_transition(agent.true_belief_of(belief, world), state, world)


def no_cost_planner(body: CartWorld, task: CartTask, planner=None, **options) -> BeliefSpacePlan:
    """NoCost's ``plan``: the same planner with the action cost set to 0 (the discount unchanged,
    as the authors').

    :param planner: the replaced planner, ignored.
    :param options: passed on to the planner (``tol``, ``max_iterations``).
    """
    return reachable_belief_planner(body, dataclasses.replace(task, cost=0.0), **options)


def observer(scene: CartScene, scenario: CartScenario, beta: float):
    """The observer's generative program for one watched path.

    Latents: ``agent_prior`` (uniform over the scenario's candidate priors) and ``world``
    (uniform over the worlds of its phase); one observed site ``action_t`` per step.

    :param beta: the agent's softmax inverse temperature (> 0).
    :returns: the agent's belief indices along the path.
    """
    plan = ige.plan(scene.world, scene.task)
    agent = CartAgent(scene, plan, beta)
    rows = scene.prior_rows(scenario.phase)
    k = pyro.sample("agent_prior", dist.Categorical(torch.full((len(rows),), 1.0 / len(rows))))
    w = pyro.sample("world", dist.Categorical(logits=scene.world_prior(scenario.phase).log()))
    belief = plan.beliefs.initial[rows[k]]
    held = []
    for t, (state, action) in enumerate(zip(scenario.states, scenario.actions)):
        belief = ige.update_belief(agent, belief, state, w).sample()
        held.append(belief)
        pyro.sample(f"action_{t}", ige.act(agent, belief, state, w), obs=torch.tensor(action))
    return held


def arrangement_probs(scene: CartScene, world_probs: torch.Tensor) -> torch.Tensor:
    """Sum a posterior over the worlds into the 6 rated arrangements.

    :param world_probs: (..., W) probabilities over the 24 worlds.
    :returns: (..., 6), arrangements in the stimuli file's order (w1..w6).
    """
    onehot = torch.nn.functional.one_hot(scene.world.arrangement, 6).to(world_probs.dtype)
    return world_probs @ onehot
