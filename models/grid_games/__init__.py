"""Joint intentions in grid games: coordinate to cooperate or compete (Kleiman-Weiner et al. 2016)."""

from ppl_ige.models.common.lazy import lazy_exports

__all__ = [
    "MAPS", "GAME_KINDS", "LESIONS", "make_game", "ByIntention", "intention_model",
    "intention_log_odds", "weight_posterior", "Round", "Match", "play_match", "play_round",
    "policy_tables", "PolicyTables", "W_GRID",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "MAPS": ".model",
    "GAME_KINDS": ".model",
    "LESIONS": ".model",
    "W_GRID": ".model",
    "make_game": ".model",
    "ByIntention": ".model",
    "planners": ".model",
    "intention_model": ".model",
    "intention_log_odds": ".model",
    "Round": ".model",
    "Match": ".model",
    "PolicyTables": ".model",
    "policy_tables": ".model",
    "weight_posterior": ".model",
    "play_match": ".model",
    "play_round": ".model",
})
