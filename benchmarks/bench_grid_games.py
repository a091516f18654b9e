"""Grid games (Kleiman-Weiner et al. 2016): speed of planning and repeated play, and joint success.

    python benchmarks/bench_grid_games.py [--seeds 60] [--rounds 30] [--sensitivity]

Prints (1) the time of value iteration per game (joint Q at one weight, the 21-weight grid,
level-1), (2) the time of a 30-round match of game D, cold (planning included: the match
builds its own policy tables) and warm (tables built once and passed in), against a budget
of 2 s, (3) the per-round joint success of the full model and the two lesions in each game,
the mean over seeded matches with a 95% interval (1.96 standard errors over matches), and
how many matches fell into mutual competition and how many left it, with the mean length
of a spell, and (4) with ``--sensitivity``, the full model's joint success per game over
beta and the reciprocity rule.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from ppl_ige.models import grid_games as gg
from ppl_ige.planning.joint_planning import joint_q
from ppl_ige.planning.level_k import LevelKPlanner
from ppl_ige.planning.markov_game import PlayerTask


def best_of(fn, repeat=5):
    """``(best, median)`` seconds of ``repeat`` calls of ``fn``."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times)


def main():
    """Print the three tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=60)
    parser.add_argument("--sensitivity", action="store_true", help="also the table over beta and the rule")
    parser.add_argument("--rounds", type=int, default=30)
    args = parser.parse_args()

    print("value iteration (best / median of 5, seconds)")
    print(f"{'game':>4} {'states':>6} {'joint Q':>15} {'21 weights':>15} {'level-1':>15}")
    for name in "ABCD":
        game = gg.make_game(name)
        a = best_of(lambda: joint_q(game, 0.5))
        b = best_of(lambda: joint_q(game, gg.W_GRID))
        c = best_of(lambda: LevelKPlanner(k=1)(game, PlayerTask(0)))
        print(f"{name:>4} {game.n_states:>6} {a[0]:>7.4f}/{a[1]:<7.4f} {b[0]:>7.4f}/{b[1]:<7.4f} "
              f"{c[0]:>7.4f}/{c[1]:<7.4f}")

    cold, cold_cpu = [], []
    for seed in range(5):
        t, c = time.perf_counter(), time.process_time()
        gg.play_match("D", args.rounds, seed=seed)                  # builds its own tables
        cold.append(time.perf_counter() - t)
        cold_cpu.append(time.process_time() - c)
    tables_d = gg.PolicyTables(gg.make_game("D"), 4.0, 1)
    warm = [best_of(lambda s=s: gg.play_match("D", args.rounds, seed=s, tables=tables_d), repeat=1)[0]
            for s in range(20)]
    print(f"\n{args.rounds}-round match of game D: cold (planning included) median "
          f"{statistics.median(cold):.3f} s (max {max(cold):.3f}); warm median "
          f"{statistics.median(warm):.4f} s (max {max(warm):.4f}); budget 2 s")
    print(f"cold CPU time (process_time, all threads) median {statistics.median(cold_cpu):.3f} s")

    print(f"\nper-round joint success, mean over {args.seeds} seeded matches of {args.rounds} rounds "
          "(95% interval)")
    print(f"{'game':>4} {'kind':>12} {'full model':>15} {'only-coop':>15} {'only-compete':>15}  "
          "mutual competition")
    for name in "ABCD":
        tables, row = gg.PolicyTables(gg.make_game(name), 4.0, 1), []
        for lesion in (None, "only-cooperate", "only-compete"):
            matches = [gg.play_match(name, args.rounds, seed=s, lesion=lesion, tables=tables)
                       for s in range(args.seeds)]
            row.append(interval([m.joint_success.mean() for m in matches]))
            if lesion is None:
                spells = mutual_competition(matches)
        cells = " ".join(f"{m:>7.3f} ± {h:<5.3f}" for m, h in row)
        print(f"{name:>4} {gg.GAME_KINDS[name]:>12} {cells}  {spells}")
    if args.sensitivity:
        sensitivity(args.seeds, args.rounds)
        beta_criterion(args.seeds, args.rounds)
        lapse_criterion(args.seeds, args.rounds)
        norm_learning(args.seeds, args.rounds)
        gamma_sensitivity(args.seeds, args.rounds)


def interval(values):
    """``(mean, 1.96 standard errors)`` of ``values``."""
    values = np.asarray(values, dtype=float)
    return float(values.mean()), float(1.96 * values.std(ddof=1) / np.sqrt(len(values)))


def mutual_competition_counts(matches) -> tuple[int, int, list]:
    """``(entered, left, spells)``: how many matches reached a round where both competed, how many
    left it, and the lengths (rounds) of every spell of mutual competition."""
    entered = left = 0
    spells = []
    for m in matches:
        mutual = (np.array([r.intentions for r in m.rounds]) == 0).all(1)
        if not mutual.any():
            continue
        entered += 1
        left += bool((~mutual[np.argmax(mutual):]).any())
        run = 0
        for v in list(mutual) + [False]:
            if v:
                run += 1
            elif run:
                spells.append(run)
                run = 0
    return entered, left, spells


def mutual_competition(matches) -> str:
    """:func:`mutual_competition_counts` as a line of the table."""
    entered, left, spells = mutual_competition_counts(matches)
    mean = f"{np.mean(spells):.1f}" if spells else "-"
    return f"entered {entered}, left {left}, mean spell {mean} rounds"


def beta_criterion(seeds: int, rounds: int) -> None:
    """Two cooperators' joint success per game over beta, norms off (the criterion for beta,
    chosen first)."""
    print(f"\nonly-cooperate, norms off, mean over {seeds} matches: the smallest beta at which every "
          "game is >= 0.75")
    for beta in (2.0, 3.0, 4.0, 6.0):
        tables = {n: gg.PolicyTables(gg.make_game(n), beta, 1) for n in "ABCD"}
        rates = {n: np.mean([gg.play_match(n, rounds, seed=s, beta=beta, lesion="only-cooperate",
                                           norm_weight=0.0, tables=tables[n]).joint_success
                             for s in range(seeds)]) for n in "ABCD"}
        print(f"  beta {beta:g}: " + " ".join(f"{n} {r:.3f}" for n, r in rates.items())
              + f"  min {min(rates.values()):.3f}")


def lapse_criterion(seeds: int, rounds: int) -> None:
    """How many matches that fall into mutual competition leave it, over the lapse, norms off
    (the criterion for the lapse, chosen second, at beta 4)."""
    tables = {n: gg.PolicyTables(gg.make_game(n), 4.0, 1) for n in "ABCD"}
    print(f"\nmutual competition left, norms off, {seeds} matches a game: the smallest lapse with >= 80%")
    for lapse in (0.01, 0.02, 0.05, 0.1):
        rule = gg.Reciprocity(lapse)
        counts = [mutual_competition_counts([gg.play_match(n, rounds, seed=s, rule=rule, norm_weight=0.0,
                                                           tables=tables[n]) for s in range(seeds)])
                  for n in "ABCD"]
        entered, left = (sum(c[i] for c in counts) for i in (0, 1))
        print(f"  lapse {lapse:g}: entered {entered}, left {left} ({left / entered:.2f})")


def convention_rate(matches) -> float:
    """Of the successful rounds after a successful round, the fraction that repeat its joint moves
    exactly (a convention kept)."""
    kept = total = 0
    for m in matches:
        wins = [r for r in m.rounds if r.joint_success]
        for a, b in zip(wins, wins[1:]):
            total += 1
            kept += int(a.moves.shape == b.moves.shape and (a.moves == b.moves).all())
    return kept / total if total else float("nan")


def norm_learning(seeds: int, rounds: int, grid=(0.0, 0.1, 0.25, 0.5, 1.0)) -> None:
    """The norm weight chosen on tuning seeds (the best mean joint success in rounds 11-30 over
    the four games), then the full model with and without it on held-out seeds."""
    tables = {n: gg.PolicyTables(gg.make_game(n), 4.0, 1) for n in "ABCD"}

    def late(eta, seed_range):
        return np.mean([np.mean([gg.play_match(n, rounds, seed=s, norm_weight=eta, tables=tables[n])
                                 .joint_success[10:] for s in seed_range]) for n in "ABCD"])

    tuned = {eta: late(eta, range(seeds)) for eta in grid}
    best = max(tuned, key=tuned.get)
    print(f"\nnorm weight on tuning seeds 0..{seeds - 1} (joint success, rounds 11-{rounds}, mean of games): "
          + ", ".join(f"{eta:g}: {v:.3f}" for eta, v in tuned.items()) + f"; chosen {best:g}")
    held = range(1000, 1000 + seeds)
    print(f"held-out seeds 1000..{999 + seeds}: joint success rounds 1-10 / 11-{rounds}, convention kept")
    for eta in (0.0, best):
        cells = []
        for n in "ABCD":
            ms = [gg.play_match(n, rounds, seed=s, norm_weight=eta, tables=tables[n]) for s in held]
            js = np.array([m.joint_success for m in ms])
            cells.append(f"{n} {js[:, :10].mean():.3f}/{js[:, 10:].mean():.3f} ({convention_rate(ms):.2f})")
        print(f"  norm weight {eta:g}: " + "  ".join(cells))


def gamma_sensitivity(seeds: int, rounds: int) -> None:
    """Over the games' discount: two cooperators with norms off (the beta criterion, which picks
    the discount too) and the full model."""
    from ppl_ige.planning.markov_game import MarkovGame

    print(f"\ndiscount: only-cooperate with norms off (every game >= 0.75?), and the full model, "
          f"{seeds} matches")
    for gamma in (0.8, 0.85, 0.9, 0.95):
        coop, full = [], []
        for n in "ABCD":
            tables = gg.PolicyTables(MarkovGame(gg.make_game(n).grid, name=n, gamma=gamma), 4.0, 1)
            coop.append(np.mean([gg.play_match(n, rounds, seed=s, lesion="only-cooperate", norm_weight=0.0,
                                               tables=tables).joint_success for s in range(seeds)]))
            full.append(interval([gg.play_match(n, rounds, seed=s, tables=tables).joint_success.mean()
                                  for s in range(seeds)]))
        print(f"  gamma {gamma:g}: cooperators " + " ".join(f"{n} {c:.3f}" for n, c in zip("ABCD", coop))
              + f" (min {min(coop):.3f}); full model "
              + "  ".join(f"{n} {m:.3f} ± {h:.3f}" for n, (m, h) in zip("ABCD", full)))


def sensitivity(seeds: int, rounds: int) -> None:
    """The full model's per-round joint success per game over beta and the reciprocity rule."""
    rules = {"threshold, lapse 0.05": gg.Reciprocity(0.05), "threshold, lapse 0.1": gg.Reciprocity(0.1),
             "threshold, lapse 0.05, inertia 0.5": gg.Reciprocity(0.05, 0.5),
             "matching, lapse 0.05": gg.Reciprocity(0.05, rule="matching")}
    print(f"\nsensitivity: full model, mean over {seeds} matches (95% interval)")
    print(f"{'beta':>5} {'rule':>36} " + " ".join(f"{n:>13}" for n in "ABCD") + "  coordination > dilemmas")
    for beta in (2.0, 3.0, 4.0, 6.0):
        tables = {n: gg.PolicyTables(gg.make_game(n), beta, 1) for n in "ABCD"}
        for label, rule in rules.items():
            cells = {n: interval([gg.play_match(n, rounds, seed=s, beta=beta, rule=rule, tables=tables[n])
                                  .joint_success.mean() for s in range(seeds)]) for n in "ABCD"}
            holds = min(cells["A"][0], cells["B"][0]) > max(cells["C"][0], cells["D"][0])
            print(f"{beta:>5g} {label:>36} " + " ".join(f"{m:>6.3f}±{h:<6.3f}" for m, h in cells.values())
                  + f"  {'yes' if holds else 'no'}")


if __name__ == "__main__":
    main()
