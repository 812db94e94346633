"""Methods: DDPG/DQN cores (SB3 subclasses), HER, HER+ and DHER replay, dense rewards."""

from .dher import DHERReplayBuffer
from .dher_search import MatchIndex, find_matches
from .herplus import HerPlusReplayBuffer
from .methods import ALGOS, METHODS, AlgoSpec, Method, get_algo, get_method

__all__ = [
    "DHERReplayBuffer", "HerPlusReplayBuffer", "MatchIndex", "find_matches",
    "ALGOS", "METHODS", "AlgoSpec", "Method", "get_algo", "get_method",
]
