"""``ppl-ige grid-game``: repeated play of a grid game between two model players
(Kleiman-Weiner et al. 2016)."""

from __future__ import annotations

from ..cli import add_command, finite_at_least, integer_at_least


def register(subparsers) -> None:
    """Add the ``grid-game`` command.

    :param subparsers: the CLI's subparsers.
    """
    p = add_command(subparsers, "grid-game",
                    help="two model players cooperate or compete in a grid game (Kleiman-Weiner 2016)",
                    description="Repeated play of grid game A-D between two model players that infer each "
                                "other's intention (cooperate / compete) move by move and reciprocate.",
                    seed_help="random seed (opening intentions, moves)", json_help="print one JSON object")
    p.add_argument("game", choices=["A", "B", "C", "D"], help="A, B: coordination games; C, D: dilemmas")
    p.add_argument("--rounds", type=integer_at_least(1), default=30, help="rounds to play (default 30)")
    p.add_argument("--lesion", choices=["only-cooperate", "only-compete"], default=None,
                   help="fix both players' intention (the paper's lesioned models)")
    p.add_argument("--beta", type=finite_at_least(0), default=4.0,
                   help="inverse temperature of the Boltzmann policies (default 4)")
    p.add_argument("--norm-bonus", type=finite_at_least(0), default=0.0,
                   help="weight of the norm bonus (counts of past joint actions added to the joint Q)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Play one match and print it (a table, or one JSON object with ``--json``).

    :param args: the parsed arguments.
    :returns: the exit status, 0.
    """
    from ppl_ige.models.cli import print_json
    from ppl_ige.models.grid_games import PolicyTables, make_game, play_match

    tables = PolicyTables(make_game(args.game), beta=args.beta)
    match = play_match(args.game, rounds=args.rounds, seed=args.seed, lesion=args.lesion, beta=args.beta,
                       norm_weight=args.norm_bonus, tables=tables)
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
    return 0
