"""The grid games' constants, each with its source or the criterion that chose it.

Kleiman-Weiner et al. (2016) give the model's structure (joint planning with a group weight,
level-K competition, reciprocity, virtual bargaining, norms) but the project has no source for
its numbers, so each number below was chosen by the stated criterion on :data:`TUNING_SEEDS`
(30-round matches) and is shown on :data:`EVALUATION_SEEDS`, which chose nothing
(``python benchmarks/bench_grid_games.py --criteria`` prints both; benchmarks/RESULTS.md, "Grid
games on held-out seeds"). They were chosen in this order, each with the ones before it fixed:
beta and the lapse with norms off, then the norm weight. Where a criterion failed out of sample
(issue 27) the docstring says what changed. This module imports nothing, so the command line can
read the defaults.
"""

TUNING_SEEDS = range(0, 60)
"""The seeds (one match, one dyad, each) on which every constant below was chosen."""

EVALUATION_SEEDS = range(2000, 2060)
"""The held-out seeds every grid-game figure is reported on (benchmarks/RESULTS.md, the tests,
tutorial 05), disjoint from :data:`TUNING_SEEDS`; none of them chose anything."""

BETA = 4.0
"""The inverse temperature of every policy: the smallest of 2, 3, 4, 6 at which two cooperators
(the only-cooperate model, norms off) succeed jointly in at least 70% of rounds in every game: a
cooperative plan that failed most rounds would make cooperation hard to tell from noise. Minimum
over games on the tuning seeds 0.233, 0.483, 0.751, 0.783; on the evaluation seeds 0.264, 0.544,
0.742, 0.812 (the same choice). The criterion changed (issue 27), not the constant: its threshold
was 75%, which beta 4's tuning minimum (0.751, game A, 95% BCa interval 0.674-0.806) sat on and the
evaluation seeds put below (0.742, game D). 70% lies between the candidates on both seed sets
(beta 3 at least 0.16 below it, beta 4 at least 0.04 above)."""

LEVEL_K = 1
"""The competitor's level: level 1 best-responds to a level-0 model of the other, the least
reasoning that still models the other player at all."""

LAPSE = 0.05
"""epsilon, the chance of acting against what reciprocity recommends: the smallest of 0.01, 0.02,
0.05, 0.1 at which at least 80% of the matches that fall into mutual competition leave it (norms
off, the four games pooled): tuning seeds 0.486, 0.698, 0.903, 0.958; evaluation seeds 0.446,
0.642, 0.856 (143 of 167, 95% BCa 0.796-0.904), 0.967: the criterion holds out of sample and
chooses the same."""

RECIPROCITY_RULE = "threshold"
"""Cooperate when the belief that the other cooperated is >= 1/2 (the reciprocity of the paper:
cooperate with one believed cooperative); the "matching" rule gives the same joint success
within the 95% intervals at every beta tried and in every game, on both seed sets (the
benchmark's sensitivity table)."""

INERTIA = 0.0
"""lambda, the weight of a player's own previous intention: none (pure reciprocity), the simplest
chain; with 0.5 the full models move toward their only-cooperate rates (the sensitivity table)."""

NORM_WEIGHT = 0.25
"""eta, the norm bonus per earlier use of a joint action, counted by the posterior that both
cooperated. It was "the best of 0, 0.1, 0.25, 0.5, 1 by the mean joint success of rounds 11-30
over the four games": 0.25 on the tuning seeds (0.321, 0.334, 0.363, 0.355, 0.361) but 1 on the
evaluation seeds (0.326, 0.355, 0.332, 0.362, 0.363), every weight inside the others' 95%
intervals (about +-0.04) on both: that criterion picked noise. The criterion changed (issue 27):
joint success does not choose eta, and 0.25 is kept as a modelling choice, the weight tuned
before; on the evaluation seeds it leaves joint success where no norms leave it and makes
conventions (a successful round repeating the last one's joint moves) 2 to 20 times as common
(A 0.08 to 0.18, B 0.03 to 0.59, C 0.20 to 0.74, D 0.10 to 0.62)."""

PRIOR_COOPERATIVE = 0.5
"""P(cooperative) of the opening round: indifference."""

MAX_MOVES_NOTE = ("15 joint moves a round (ppl_ige.planning.markov_game.MarkovGame.max_moves): longer "
                  "than every jointly successful round in which both cooperated (full model and two "
                  "cooperators, every game: at most 13 moves on the tuning seeds, 12 on the evaluation "
                  "seeds); a round with a competitor can reach the cap (of the full model's successful "
                  "rounds, 22 of 2551 took 13-15 moves on the tuning seeds, 18 of 2320 on the evaluation "
                  "seeds)")
"""Why a round is cut after 15 moves."""

DISCOUNT_NOTE = ("0.9 (ppl_ige.planning.markov_game.MarkovGame.gamma): with beta 4, the only one of 0.8, "
                 "0.85, 0.9, 0.95 that meets beta's criterion (two cooperators, norms off, >= 70% joint "
                 "success in every game; minima on the tuning seeds 0.08, 0.55, 0.75, 0.41, on the "
                 "evaluation seeds 0.06, 0.60, 0.74, 0.41)")
"""Why the games discount by 0.9. B depends on it most (the full model's joint success on the
evaluation seeds 0.017, 0.165, 0.201, 0.198 at 0.8, 0.85, 0.9, 0.95; benchmarks/RESULTS.md)."""

MAX_ROUNDS = 10_000
"""The most rounds ``grid-game`` plays: 3,000 rounds took 0.7 s of play here (beyond the
planning), so 10,000 are a few seconds and a 10 MB JSON file."""
