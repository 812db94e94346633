"""Methods: DDPG/DQN cores (SB3 subclasses), HER, HER+ and DHER replay, dense rewards.

The registry (``methods``) is plain data and imports no torch; the replay
buffers and the match search are imported on first use, so that reading
method names (figures, reports, status) stays light.
"""

from importlib import import_module

from .methods import ALGOS, METHODS, REPLAYS, AlgoSpec, Method, Replay, get_algo, get_method

_LAZY = {
    "DHERReplayBuffer": "dherbench.baselines.dher",
    "HerPlusReplayBuffer": "dherbench.baselines.herplus",
    "FastHerReplayBuffer": "dherbench.baselines.fast_buffer",
    "PlainReplayBuffer": "dherbench.baselines.contract",
    "MatchIndex": "dherbench.baselines.dher_search",
    "find_matches": "dherbench.baselines.dher_search",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [*_LAZY, "ALGOS", "METHODS", "REPLAYS", "AlgoSpec", "Method", "Replay", "get_algo", "get_method"]
