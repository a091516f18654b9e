"""The grid games' constants, each with its source or the criterion that chose it.

Kleiman-Weiner et al. (2016) give the model's structure (joint planning with a group weight,
level-K competition, reciprocity, virtual bargaining, norms) but the project has no source for
its numbers, so each number below was chosen by the stated criterion, measured with
``python benchmarks/bench_grid_games.py --sensitivity`` on tuning seeds 0-59 (30-round
matches) and reported on held-out seeds (benchmarks/RESULTS.md, "Repeated play as one
model"). They were chosen in this order, each with the ones before it fixed: beta and the
lapse with norms off, then the norm weight. This module imports nothing, so the command line
can read the defaults.
"""

BETA = 4.0
"""The inverse temperature of every policy: the smallest of 2, 3, 4, 6 at which two cooperators
(the only-cooperate model) succeed jointly in at least 75% of rounds in every game (minimum over
games 0.23, 0.48, 0.75, 0.78): a cooperative plan that failed most rounds would make cooperation
hard to tell from noise."""

LEVEL_K = 1
"""The competitor's level: level 1 best-responds to a level-0 model of the other, the least
reasoning that still models the other player at all."""

LAPSE = 0.05
"""epsilon, the chance of acting against what reciprocity recommends: the smallest of 0.01, 0.02,
0.05, 0.1 at which at least 80% of the matches that fall into mutual competition leave it
(0.49, 0.70, 0.90, 0.96)."""

RECIPROCITY_RULE = "threshold"
"""Cooperate when the belief that the other cooperated is >= 1/2 (the reciprocity of the paper:
cooperate with one believed cooperative); the "matching" rule gives the same joint success
within the 95% intervals at every beta tried."""

INERTIA = 0.0
"""lambda, the weight of a player's own previous intention: none (pure reciprocity), the simplest
chain; with 0.5 every full model moves toward its only-cooperate rate (the sensitivity table)."""

NORM_WEIGHT = 0.25
"""eta, the norm bonus per earlier use of a joint action, counted by the posterior that both
cooperated: the best of 0, 0.1, 0.25, 0.5, 1 by the mean joint success of rounds 11-30 over the
four games (0.321, 0.334, 0.363, 0.355, 0.361)."""

PRIOR_COOPERATIVE = 0.5
"""P(cooperative) of the opening round: indifference."""

MAX_MOVES_NOTE = ("15 joint moves a round (ppl_ige.planning.markov_game.MarkovGame.max_moves): longer "
                  "than every successful cooperative round over 240 matches (at most 13 moves, median 3-6)")
"""Why a round is cut after 15 moves."""

DISCOUNT_NOTE = ("0.9 (ppl_ige.planning.markov_game.MarkovGame.gamma): with beta 4, the only one of 0.8, "
                 "0.85, 0.9, 0.95 that meets beta's criterion (two cooperators, norms off, >= 75% joint "
                 "success in every game; minima 0.08, 0.55, 0.75, 0.41)")
"""Why the games discount by 0.9. B depends on it most (the full model's joint success 0.008,
0.236, 0.149 at 0.8, 0.9, 0.95; benchmarks/RESULTS.md)."""
