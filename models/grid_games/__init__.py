"""Joint intentions in grid games: coordinate to cooperate or compete.

Kleiman-Weiner, Ho, Austerweil, Littman & Tenenbaum (2016), "Coordinate to cooperate or
compete: abstract goals and joint intentions in social interaction" (CogSci). Two players,
blue (0) and yellow (1), play a grid game (:mod:`ppl_ige.planning.markov_game`) for many
rounds. In each round a player either cooperates (acts on its marginal of the group agent's
joint plan, :class:`~ppl_ige.planning.joint_planning.JointPlanner`) or competes (level-1
best response, :class:`~ppl_ige.planning.level_k.LevelKPlanner`), and infers which of the
two the other is doing from the other's moves.

The modules, one concept each:

* :mod:`.maps`: the four games of the paper's Fig. 3 (``MAPS``, ``GAME_KINDS``, ``make_game``);
* :mod:`.intention`: the intention model as a Pyro program (``intention_model``, the
  ``ByIntention`` planner, ``intention_log_odds``, the lesions);
* :mod:`.policies`: the policy tables a caller builds once per game (``PolicyTables``) and
  virtual bargaining's ``weight_posterior``;
* :mod:`.repeated`: repeated play as one generative model, intention chains over rounds
  (``Reciprocity``, ``filter_match``, ``repeated_play_model``);
* :mod:`.play`: repeated play sampled from it (``Round``, ``Match``, ``play_round``,
  ``play_match``) and an observer's judgments (``observe_match``);
* :mod:`.criteria`: the criteria behind the constants of :mod:`.constants` as functions of a seed
  set (tuning or evaluation seeds), the BCa interval over seeds, the payoffs by intentions;
* :mod:`.command`: ``ppl-ige grid-game``.

There is no process-wide state: plans and tables live in the stores and
:class:`PolicyTables` objects the caller creates and passes.
"""

from ppl_ige.lazy import lazy_exports

__all__ = [
    "MAPS", "GAME_KINDS", "LESIONS", "make_game", "ByIntention", "planners", "intention_model",
    "intention_log_odds", "lesioned_prior", "weight_posterior", "nearest_weight", "Round", "Match",
    "play_match", "play_round", "observe_match", "PolicyTables", "W_GRID", "Reciprocity", "RoundPolicies",
    "filter_match", "repeated_play_model",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "MAPS": ".maps",
    "GAME_KINDS": ".maps",
    "make_game": ".maps",
    "LESIONS": ".intention",
    "ByIntention": ".intention",
    "planners": ".intention",
    "intention_model": ".intention",
    "intention_log_odds": ".intention",
    "lesioned_prior": ".intention",
    "W_GRID": ".policies",
    "PolicyTables": ".policies",
    "weight_posterior": ".policies",
    "nearest_weight": ".policies",
    "Round": ".play",
    "Match": ".play",
    "play_match": ".play",
    "play_round": ".play",
    "observe_match": ".play",
    "Reciprocity": ".repeated",
    "RoundPolicies": ".repeated",
    "filter_match": ".repeated",
    "repeated_play_model": ".repeated",
})
