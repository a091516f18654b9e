"""Grid games (Kleiman-Weiner et al. 2016): speed, joint success on held-out seeds, and the criteria
behind every constant, chosen on tuning seeds and shown on evaluation seeds.

    python benchmarks/bench_grid_games.py [--rounds 30] [--criteria] [--n-seeds N]

The seed sets are named in ``models/grid_games/constants.py``: ``TUNING_SEEDS`` (0-59), on which
every constant was chosen, and ``EVALUATION_SEEDS`` (2000-2059), on which every figure of
benchmarks/RESULTS.md is reported (one seed = one dyad = one match of ``--rounds`` rounds).

Prints (1) the time of value iteration per game and of a 30-round match of game D (5 repeats),
(2) per-round joint success of the full model and the two lesions in each game, on both seed
sets, each with its 95% BCa interval over seeds (``scipy.stats.bootstrap``), and the matches
that fell into mutual competition and left it, (3) the paper's pattern on the evaluation seeds:
differences between games with BCa intervals, (4) why game B is not above the dilemmas: the full
model's joint success split by the round's intentions, and each game's payoffs by intentions,
and (5) with ``--criteria``, each constant's criterion on the tuning seeds, then the same on the
evaluation seeds (``--n-seeds`` takes the first N seeds of each set, for a quick look).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from ppl_ige.models import grid_games as gg
from ppl_ige.models.grid_games import constants as K
from ppl_ige.models.grid_games import criteria as cr
from ppl_ige.planning.joint_planning import joint_q
from ppl_ige.planning.level_k import LevelKPlanner
from ppl_ige.planning.markov_game import PlayerTask

MODELS = {"full model": None, "only cooperate": "only-cooperate", "only compete": "only-compete"}


def best_of(fn, repeat=5):
    """``(best, median, worst)`` seconds of ``repeat`` calls of ``fn``."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times), max(times)


def fmt(e) -> str:
    """``estimate [low, high]`` of a :func:`~criteria.bca` triple."""
    return f"{e[0]:.3f} [{e[1]:.3f}, {e[2]:.3f}]"


def timings(rounds: int) -> None:
    """Value iteration per game, and a match of game D cold (planning included) and warm."""
    print("value iteration (best / median / worst of 5, seconds)")
    print(f"{'game':>4} {'states':>6} {'joint Q':>24} {'21 weights':>24} {'level-1':>24}")
    for name in cr.GAMES:
        game = gg.make_game(name)
        cells = [best_of(f) for f in (lambda: joint_q(game, 0.5), lambda: joint_q(game, gg.W_GRID),
                                      lambda: LevelKPlanner(k=1)(game, PlayerTask(0)))]
        print(f"{name:>4} {game.num_states:>6} " + " ".join("{:.4f}/{:.4f}/{:.4f}".format(*c) for c in cells))
    cold = [best_of(lambda s=s: gg.play_match("D", rounds, seed=s), repeat=1)[0] for s in range(5)]
    tables_d = gg.PolicyTables(gg.make_game("D"), K.BETA, K.LEVEL_K)
    warm = [best_of(lambda s=s: gg.play_match("D", rounds, seed=s, tables=tables_d), repeat=1)[0]
            for s in range(20)]
    print(f"\n{rounds}-round match of game D: cold (planning included) median "
          f"{statistics.median(cold):.3f} s "
          f"(range {min(cold):.3f}-{max(cold):.3f}, 5 seeds); warm median {statistics.median(warm):.4f} s "
          f"(range {min(warm):.4f}-{max(warm):.4f}, 20 seeds); budget 2 s")


def play_all(seeds, rounds: int, tables: dict) -> dict:
    """``{(game, model): [Match]}``, every model on every seed."""
    return {(n, label): [gg.play_match(n, rounds, seed=s, lesion=lesion, tables=tables[n]) for s in seeds]
            for n in cr.GAMES for label, lesion in MODELS.items()}


def per_match(matches) -> np.ndarray:
    """(n,) each match's per-round joint success."""
    return np.array([m.joint_success.mean() for m in matches])


def success_table(label: str, seeds, matches: dict) -> None:
    """Joint success per game and model (BCa intervals) and mutual competition, one seed set."""
    print(f"\nper-round joint success, {label} seeds {seeds.start}-{seeds.stop - 1} ({len(seeds)} matches "
          "a cell, 95% BCa interval over seeds)")
    print("| game | kind | " + " | ".join(MODELS) + " | mutual competition: entered, left, mean spell |")
    print("|---|---|" + "---|" * (len(MODELS) + 1))
    for n in cr.GAMES:
        cells = [fmt(cr.bca(per_match(matches[n, m]))) for m in MODELS]
        spells = [cr.mutual_competition(m) for m in matches[n, "full model"]]
        lengths = [x for s in spells for x in s[2]]
        mc = f"{sum(s[0] for s in spells)}, {sum(s[1] for s in spells)}, " + \
             (f"{np.mean(lengths):.1f} rounds" if lengths else "-")
        print(f"| {n} | {gg.GAME_KINDS[n]} | " + " | ".join(cells) + f" | {mc} |")


def pattern(matches: dict) -> None:
    """The paper's pattern as differences of per-round joint success, with BCa intervals."""
    full = {n: per_match(matches[n, "full model"]) for n in cr.GAMES}
    rows = [(f"{a} - {b}", (full[a], full[b]), lambda x, y: x.mean() - y.mean())
            for a in "AB" for b in "CD"]
    rows.append(("(A + B)/2 - (C + D)/2", tuple(full[n] for n in cr.GAMES),
                 lambda a, b, c, d: (a.mean() + b.mean() - c.mean() - d.mean()) / 2))
    comp = {n: per_match(matches[n, "only compete"]) for n in cr.GAMES}
    coop = {n: per_match(matches[n, "only cooperate"]) for n in cr.GAMES}
    rows.append(("only compete: A - (C + D)/2", (comp["A"], comp["C"], comp["D"]),
                 lambda a, c, d: a.mean() - (c.mean() + d.mean()) / 2))
    rows.append(("only cooperate: (A + B)/2 - (C + D)/2", tuple(coop[n] for n in cr.GAMES),
                 lambda a, b, c, d: (a.mean() + b.mean() - c.mean() - d.mean()) / 2))
    print("\nthe pattern on the evaluation seeds (differences of per-round joint success, 95% BCa interval)")
    print("| difference | estimate [95% BCa] |")
    print("|---|---|")
    for label, samples, stat in rows:
        print(f"| {label} | {fmt(cr.bca(samples, stat))} |")


def explain_b(matches: dict, tables: dict) -> None:
    """Where the full model's joint success comes from, and each game's payoffs by intentions."""
    print("\nfull model, evaluation seeds: share of rounds by intentions (C cooperate, K compete) and "
          "joint success in them")
    print("| game | CC share, success | CK share, success | KK share, success | read: hit, false alarm |")
    print("|---|---|---|---|---|")
    for n in cr.GAMES:
        split = cr.joint_success_by_intentions(matches[n, "full model"])
        hit, false = cr.intentions_read(matches[n, "full model"])
        cells = " | ".join(f"{s:.2f}, {j:.2f}" for s, j in split.values())
        print(f"| {n} | {cells} | {hit:.2f}, {false:.2f} |")
    print("\none round at w = 0.5 by intentions (blue, yellow): blue's exact expected points, and (joint "
          "success over 1,500 rounds played)")
    print("| game | R = (C, C) | T = (K, C) | P = (K, K) | S = (C, K) | dilemma (T > R)? |")
    print("|---|---|---|---|---|---|")
    for n in cr.GAMES:
        pay = cr.payoffs(tables[n])
        cells = {k: pay[k] for k in ((1, 1), (0, 1), (0, 0), (1, 0))}
        text = " | ".join(f"{v[0][0]:.2f} ({v[2]:.2f})" for v in cells.values())
        print(f"| {n} | {text} | {'yes' if cells[0, 1][0][0] > cells[1, 1][0][0] else 'no'} |")


def beta_criterion(sets: dict, rounds: int, betas=(2.0, 3.0, 4.0, 6.0), threshold=0.7) -> None:
    """BETA: the smallest beta at which two cooperators (norms off) succeed jointly in at least
    ``threshold`` of rounds in every game."""
    print(f"\nBETA: only-cooperate, norms off; the smallest beta with every game >= {threshold} on the "
          "tuning seeds")
    print("| seeds | beta | A | B | C | D | min |")
    print("|---|---|---|---|---|---|---|")
    for label, seeds in sets.items():
        chosen = None
        for beta in betas:
            rates = cr.cooperators_success(seeds, beta, rounds)
            low = min(v.mean() for v in rates.values())
            if chosen is None and low >= threshold:
                chosen = beta
            cells = " | ".join(fmt(cr.bca(v)) for v in rates.values())
            print(f"| {label} | {beta:g} | {cells} | {low:.3f} |")
        print(f"| {label} | chosen: {chosen} | | | | | |")


def lapse_criterion(sets: dict, rounds: int, lapses=(0.01, 0.02, 0.05, 0.1), threshold=0.8) -> None:
    """LAPSE: the smallest lapse at which at least ``threshold`` of the matches that fall into mutual
    competition leave it (norms off, beta 4, the four games pooled)."""
    tables = cr.game_tables(K.BETA)
    print(f"\nLAPSE: matches that fell into mutual competition and left it, norms off; the smallest lapse "
          f"with >= {threshold} on the tuning seeds")
    print("| seeds | lapse | entered | left | fraction [95% BCa] |")
    print("|---|---|---|---|---|")
    for label, seeds in sets.items():
        chosen = None
        for lapse in lapses:
            left = cr.left_per_match(seeds, lapse, rounds, tables)
            if chosen is None and left.mean() >= threshold:
                chosen = lapse
            print(f"| {label} | {lapse:g} | {len(left)} | {int(left.sum())} | {fmt(cr.bca(left))} |")
        print(f"| {label} | chosen: {chosen} | | | |")


def norm_criterion(sets: dict, rounds: int, grid=(0.0, 0.1, 0.25, 0.5, 1.0)) -> None:
    """NORM_WEIGHT: the best norm weight by the full model's joint success in rounds 11-30 (the
    four games' mean), then joint success early / late and conventions kept with and without it."""
    tables = cr.game_tables(K.BETA)
    print("\nNORM_WEIGHT: full model, joint success in rounds 11-30 (mean of the four games, 95% BCa "
          "over seeds)")
    print("| seeds | " + " | ".join(f"{eta:g}" for eta in grid) + " | best |")
    print("|---|" + "---|" * (len(grid) + 1))
    for label, seeds in sets.items():
        late = {eta: cr.bca(cr.late_success(seeds, eta, rounds, tables)) for eta in grid}
        best = max(late, key=lambda eta: late[eta][0])
        print(f"| {label} | " + " | ".join(fmt(v) for v in late.values()) + f" | {best:g} |")
    seeds = sets["evaluation"]
    print("\nevaluation seeds: joint success rounds 1-10 / 11-30, and (convention kept)")
    print("| norm weight | A | B | C | D |")
    print("|---|---|---|---|---|")
    for eta in (0.0, K.NORM_WEIGHT):
        cells = []
        for n in cr.GAMES:
            ms = [gg.play_match(n, rounds, seed=s, norm_weight=eta, tables=tables[n]) for s in seeds]
            js = np.array([m.joint_success for m in ms])
            cells.append(f"{js[:, :10].mean():.3f} / {js[:, 10:].mean():.3f} ({cr.convention_rate(ms):.2f})")
        print(f"| {eta:g} | " + " | ".join(cells) + " |")


def discount_criterion(sets: dict, rounds: int, gammas=(0.8, 0.85, 0.9, 0.95), threshold=0.7) -> None:
    """The discount: beta's criterion (two cooperators, norms off, every game >= ``threshold``) over
    the discount at beta 4, and the full model of game B (the game that depends on it most)."""
    print(f"\ndiscount: only-cooperate, norms off (min over games; >= {threshold}?), and the full model in B")
    print("| seeds | gamma | cooperators A, B, C, D | min | full model, B |")
    print("|---|---|---|---|---|")
    for label, seeds in sets.items():
        for gamma in gammas:
            coop = cr.cooperators_success(seeds, K.BETA, rounds, gamma=gamma)
            full = cr.bca(cr.success_per_match("B", seeds, cr.game_tables(K.BETA, gamma=gamma), rounds))
            low = min(v.mean() for v in coop.values())
            print(f"| {label} | {gamma:g} | " + ", ".join(f"{v.mean():.3f}" for v in coop.values())
                  + f" | {low:.3f} | {fmt(full)} |")


def rule_sensitivity(sets: dict, rounds: int) -> None:
    """RECIPROCITY_RULE and INERTIA: the full model over beta and the rule (threshold or matching),
    and with inertia 0.5 at beta 4."""
    rows = [(beta, "threshold", gg.Reciprocity(0.05)) for beta in (2.0, 3.0, 4.0, 6.0)]
    rows += [(beta, "matching", gg.Reciprocity(0.05, rule="matching")) for beta in (2.0, 3.0, 4.0, 6.0)]
    rows.append((4.0, "threshold, inertia 0.5", gg.Reciprocity(0.05, 0.5)))
    print("\nsensitivity: full model (lapse 0.05, norms on), 95% BCa over seeds")
    print("| seeds | beta | rule | A | B | C | D |")
    print("|---|---|---|---|---|---|---|")
    for label, seeds in sets.items():
        tables = {}
        for beta, name, rule in rows:
            tables.setdefault(beta, cr.game_tables(beta))
            cells = [cr.bca(cr.success_per_match(n, seeds, tables[beta], rounds, rule=rule))
                     for n in cr.GAMES]
            print(f"| {label} | {beta:g} | {name} | " + " | ".join(fmt(c) for c in cells) + " |")


def main():
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=30)
    parser.add_argument("--criteria", action="store_true",
                        help="also every constant's criterion, both seed sets")
    parser.add_argument("--n-seeds", type=int, default=None,
                        help="the first N seeds of each set (a quick look)")
    parser.add_argument("--no-timing", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    sets = {"tuning": K.TUNING_SEEDS, "evaluation": K.EVALUATION_SEEDS}
    if args.n_seeds:
        sets = {k: v[:args.n_seeds] for k, v in sets.items()}
    if not args.no_timing:
        timings(args.rounds)
    tables = cr.game_tables(K.BETA)
    played = {label: play_all(seeds, args.rounds, tables) for label, seeds in sets.items()}
    for label, seeds in sets.items():
        success_table(label, seeds, played[label])
    pattern(played["evaluation"])
    explain_b(played["evaluation"], tables)
    for label in sets:
        wins = [r for m in played[label].values() for match in m for r in match.rounds if r.joint_success]
        both = max(len(r.moves) for r in wins if r.intentions.all())
        print(f"\nthe longest jointly successful round, {label} seeds, every game and model: both "
              f"cooperating {both} moves, any {max(len(r.moves) for r in wins)} (the cap is "
              f"{gg.make_game('A').max_moves})")
    if args.criteria:
        for criterion in (beta_criterion, lapse_criterion, norm_criterion, discount_criterion,
                          rule_sensitivity):
            criterion(sets, args.rounds)


if __name__ == "__main__":
    main()
