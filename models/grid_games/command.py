"""``ppl-ige grid-game``: repeated play of a grid game between two model players
(Kleiman-Weiner et al. 2016)."""

from __future__ import annotations

from ..common.cli_support import add_command, finite_between, integer_between
from .constants import BETA, MAX_ROUNDS, NORM_WEIGHT

MAX_BETA = 1e4
"""The largest inverse temperature (and norm bonus): at 10^4 every policy is deterministic to
machine precision, and 10^308 overflowed to NaN probabilities."""

rounds_type = integer_between(1, MAX_ROUNDS, "a round is about 0.3 ms of play and 1 KB of output; more is "
                                             "a run without end")
"""The argparse type of ``--rounds`` (``grid-game`` and ``sweep grid-game``)."""
beta_type = finite_between(0, MAX_BETA, "beyond it every policy is already deterministic, and beta x Q "
                                        "overflows")
"""The argparse type of ``--beta``."""
norm_bonus_type = finite_between(0, MAX_BETA, "a bonus that large overflows the players' softmax")
"""The argparse type of ``--norm-bonus``."""


def register(subparsers) -> None:
    """Add the ``grid-game`` command.

    :param subparsers: the CLI's subparsers.
    """
    p = add_command(subparsers, "grid-game",
                    help="two model players cooperate or compete in a grid game (Kleiman-Weiner 2016)",
                    description="Repeated play of grid game A-D between two model players that infer each "
                                "other's intention (cooperate / compete) move by move and reciprocate. "
                                "With --observe FILE, the same model judges a recorded match instead: "
                                "P(each player cooperates) after every move.",
                    seed_help="random seed (opening intentions, moves)", json_help="print one JSON object",
                    plot_help="write a figure of P(blue cooperates) and P(yellow cooperates) over the moves "
                              "(PNG, ...)")
    p.add_argument("game", choices=["A", "B", "C", "D"], help="A, B: coordination games; C, D: dilemmas")
    p.add_argument("--rounds", type=rounds_type, default=None,
                   help="rounds to play (default 30; not with --observe)")
    p.add_argument("--lesion", choices=["only-cooperate", "only-compete"], default=None,
                   help="fix both players' intention (the paper's lesioned models); with --observe, the "
                        "observer's model (default the full model, whatever the file's lesion)")
    p.add_argument("--beta", type=beta_type, default=BETA,
                   help=f"inverse temperature of the Boltzmann policies (default {BETA:g})")
    p.add_argument("--norm-bonus", type=norm_bonus_type, default=NORM_WEIGHT,
                   help="weight of the norm bonus (counts of past joint actions, each round counted by the "
                        f"posterior that both cooperated, added to the joint Q; default {NORM_WEIGHT:g}, 0: "
                        "no norms)")
    p.add_argument("--observe", metavar="FILE",
                   help="judge the recorded match in FILE (the JSON grid-game --json prints, or any file "
                        "with its \"rounds\" and \"moves\"; \"states\" needed only in a round with a "
                        "contest)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Play one match and print it (a table, or one JSON object with ``--json``), or with
    ``--observe`` judge a recorded one.

    :param args: the parsed arguments.
    :returns: the exit status, 0.
    """
    from ..common.cli_support import print_json

    if args.observe is not None:
        return _observe(args)
    from . import PolicyTables, make_game, play_match

    args.rounds = 30 if args.rounds is None else args.rounds
    tables = PolicyTables(make_game(args.game), beta=args.beta)
    match = play_match(args.game, rounds=args.rounds, seed=args.seed, lesion=args.lesion, beta=args.beta,
                       norm_weight=args.norm_bonus, tables=tables)
    if args.plot:
        from ..common.cli_support import save_figure
        from .observe import Judgment
        from .observe_plots import plot_judgments

        rows = [Judgment(i, t, tuple(pair), float(p[1]), float(p[0]))
                for i, r in enumerate(match.rounds) for t, (pair, p) in enumerate(zip(r.to_json()["moves"],
                                                                                      r.p_trace))]
        save_figure(plot_judgments, args.plot, rows, title=f"game {args.game}: the players' beliefs")
    if args.json:
        print_json(match.to_json())
        return 0
    label = args.lesion or "full model"
    print(f"game {args.game} ({label}), {args.rounds} rounds, seed {args.seed}")
    print(f"{'round':>5} {'joint':>5} {'scores b,y':>11} {'intent b,y':>11} {'P(coop) b,y':>13} "
          f"{'w':>5}  moves")
    for i, r in enumerate(match.rounds, 1):
        moves = " ".join(f"{b[0] if b != 'stay' else '-'}{y[0] if y != 'stay' else '-'}"
                         for b, y in r.to_json()["moves"])
        intent = "".join("C" if x else "K" for x in r.intentions)
        print(f"{i:>5} {'yes' if r.joint_success else 'no':>5} {r.scores[0]:>5.0f},{r.scores[1]:<5.0f} "
              f"{intent:>11} {r.p_cooperative[0]:>6.3f},{r.p_cooperative[1]:<6.3f} {r.w:>5.2f}  {moves}")
    success = match.joint_success
    print(f"joint success in {success.sum()} of {len(success)} rounds ({success.mean():.0%}); "
          "intent C = cooperate, K = compete (level-K)")
    if args.plot:
        print(f"figure: {args.plot}")
    return 0


def _observe(args) -> int:
    """``--observe FILE``: the model's judgments of a recorded match, move by move.

    :param args: the parsed arguments.
    :returns: the exit status, 0.
    :raises CliError: for a file that is not a valid match of the game, or options of play.
    """
    from ..common.cli_support import CliError, print_json, save_figure
    from . import PolicyTables, make_game
    from .observe import judgments, read_recorded_match

    if args.rounds is not None:
        raise CliError("--rounds does not apply with --observe (the file's rounds are judged)")
    game = make_game(args.game)
    try:
        recorded = read_recorded_match(args.observe, game)
    except ValueError as e:
        raise CliError(f"--observe: {e}") from None
    tables = PolicyTables(game, beta=args.beta)
    rows, ws = judgments(tables, recorded, lesion=args.lesion, norm_weight=args.norm_bonus)
    if args.plot:
        from .observe_plots import plot_judgments

        save_figure(plot_judgments, args.plot, rows, title=f"game {args.game}: the observer's judgments")
    if args.json:
        print_json({
            "game": args.game,
            "observed_rounds": len(recorded.rounds),
            "lesion": args.lesion,
            "judgments": [{"round": j.round, "move": j.move, "moves": list(j.actions),
                           "p_cooperative": [j.p_blue, j.p_yellow]} for j in rows],
            "w": [float(w) for w in ws],
        })
        return 0
    label = args.lesion or "full model"
    played = f"; the file's players: {recorded.lesion}" if recorded.lesion else ""
    print(f"game {args.game}: observing {len(recorded.rounds)} recorded rounds from {args.observe} "
          f"({label}{played}); rounds and moves count from 0")
    print(f"{'round':>5} {'move':>4} {'blue':>5} {'yellow':>6}  {'P(blue coop)':>12} {'P(yellow coop)':>14}")
    for j in rows:
        print(f"{j.round:>5} {j.move:>4} {j.actions[0]:>5} {j.actions[1]:>6}  {j.p_blue:>12.3f} "
              f"{j.p_yellow:>14.3f}")
    print("per round, at its last move:")
    print(f"{'round':>5} {'moves':>5} {'w':>5}  {'P(blue coop)':>12} {'P(yellow coop)':>14} {'P(both)':>8}")
    for r, ((_, moves), w) in enumerate(zip(recorded.rounds, ws)):
        last = [j for j in rows if j.round == r][-1]
        print(f"{r:>5} {len(moves):>5} {w:>5.2f}  {last.p_blue:>12.3f} {last.p_yellow:>14.3f} "
              f"{last.p_blue * last.p_yellow:>8.3f}")
    if args.plot:
        print(f"figure: {args.plot}")
    return 0
