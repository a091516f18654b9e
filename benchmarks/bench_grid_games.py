"""Grid games (Kleiman-Weiner et al. 2016): speed of planning and repeated play, and joint success.

    python benchmarks/bench_grid_games.py [--seeds 12] [--rounds 30]

Prints (1) the time of value iteration per game (joint Q at one weight, the 21-weight grid,
level-1), (2) the time of a 30-round match of game D, cold (planning included: the match
builds its own policy tables) and warm (tables built once and passed in), against a budget
of 2 s, and (3) the mean per-round joint success of the full model and the two lesions in
each game.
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
    parser.add_argument("--seeds", type=int, default=12)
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

    print(f"\nper-round joint success, mean over {args.seeds} seeded matches of {args.rounds} rounds")
    print(f"{'game':>4} {'kind':>12} {'full model':>11} {'only-coop':>10} {'only-compete':>13}")
    for name in "ABCD":
        tables, row = gg.PolicyTables(gg.make_game(name), 4.0, 1), []
        for lesion in (None, "only-cooperate", "only-compete"):
            matches = [gg.play_match(name, args.rounds, seed=s, lesion=lesion, tables=tables)
                       for s in range(args.seeds)]
            row.append(np.mean([m.joint_success for m in matches]))
        print(f"{name:>4} {gg.GAME_KINDS[name]:>12} {row[0]:>11.3f} {row[1]:>10.3f} {row[2]:>13.3f}")


if __name__ == "__main__":
    main()
