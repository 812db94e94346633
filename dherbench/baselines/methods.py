"""The six methods and the algorithms under them, as data.

A method is a replay strategy plus a reward type; an algorithm is an SB3 class
plus the companion code's hyperparameters and schedule. Grids and the CLI use
the names below; adding a method or an algorithm is one entry here.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

from stable_baselines3 import SAC, TD3
from stable_baselines3.common.buffers import DictReplayBuffer

from .algorithms import CompanionDDPG, CompanionDQN, RecordsTrainStats
from .dher import DHERReplayBuffer
from .fast_buffer import FastHerReplayBuffer
from .herplus import HerPlusReplayBuffer


@dataclass(frozen=True)
class Method:
    name: str
    label: str  # legend name; "{algo}" is replaced by DDPG / DQN / ...
    replay: str  # key of REPLAYS
    reward_type: str  # sparse, dense, dense2

    def legend(self, algo: str) -> str:
        return self.label.format(algo=ALGOS[algo].label)


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("plain", "{algo}", "plain", "sparse"),
        Method("her", "{algo}+HER", "her", "sparse"),
        Method("dense", "{algo} (dense)", "plain", "dense"),
        Method("dense2", "{algo} (dense-2)", "plain", "dense2"),
        Method("herplus", "HER+", "herplus", "sparse"),
        Method("dher", "DHER", "dher", "sparse"),
    )
}

# replay name -> (buffer class, keyword arguments); task-dependent ones are filled in by replay_kwargs
REPLAYS = {
    "plain": (DictReplayBuffer, {}),
    # stock SB3 HER sampling, exact speed-ups only (fast_buffer.py; same batches for the same seed)
    "her": (FastHerReplayBuffer, {"n_sampled_goal": 4, "goal_selection_strategy": "future"}),
    "herplus": (HerPlusReplayBuffer, {"n_sampled_goal": 4}),
    "dher": (DHERReplayBuffer, {"future_p": 0.8}),
}


def replay_kwargs(method: Method, distance_threshold: float, terminates_on_success: bool, seed: int) -> dict:
    cls, kwargs = REPLAYS[method.replay]
    kwargs = dict(kwargs)
    if cls is DHERReplayBuffer:
        kwargs.update(distance_threshold=distance_threshold, terminal_on_success=terminates_on_success,
                      index_seed=seed)
    elif cls is HerPlusReplayBuffer:
        kwargs.update(terminal_on_success=terminates_on_success)
    return kwargs


REPLAY_PREFIX = "replay."  # a hyperparameter named replay.NAME is the replay buffer's option NAME
_BUILT_BY_SB3 = {"self", "buffer_size", "observation_space", "action_space", "env", "device", "n_envs"}


def _init_parameters(cls: type) -> set[str]:
    """Keyword names ``cls(...)`` accepts, following ``**kwargs`` up the class hierarchy."""
    names: set[str] = set()
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        parameters = inspect.signature(klass.__init__).parameters.values()
        names |= {p.name for p in parameters if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
        if not any(p.kind is p.VAR_KEYWORD for p in parameters):
            break
    return names


def split_replay_options(method: Method, hyperparameters: dict) -> tuple[dict, dict]:
    """(the algorithm's hyperparameters, the replay buffer's ``replay.NAME`` options), names checked."""
    options = {k[len(REPLAY_PREFIX):]: v for k, v in hyperparameters.items() if k.startswith(REPLAY_PREFIX)}
    rest = {k: v for k, v in hyperparameters.items() if not k.startswith(REPLAY_PREFIX)}
    if options:
        cls = REPLAYS[method.replay][0]
        valid = sorted(_init_parameters(cls) - _BUILT_BY_SB3)
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise ValueError(f"unknown replay option {', '.join(REPLAY_PREFIX + u for u in unknown)} for method "
                             f"{method.name} ({cls.__name__}); choose from {', '.join(REPLAY_PREFIX + v for v in valid)}")
    return rest, options


class StatsTD3(RecordsTrainStats, TD3):
    pass


class StatsSAC(RecordsTrainStats, SAC):
    pass


class StatsCompanionDDPG(RecordsTrainStats, CompanionDDPG):
    pass


class StatsCompanionDQN(RecordsTrainStats, CompanionDQN):
    pass


@dataclass(frozen=True)
class AlgoSpec:
    """An SB3 class with its hyperparameters and the epoch schedule it trains on.

    ``n_envs`` episodes run in parallel; an epoch is ``episodes_per_epoch``
    training episodes followed by ``test_episodes`` deterministic ones.
    """

    name: str
    label: str
    cls: type
    discrete: bool
    hyperparameters: dict = field(default_factory=dict)
    n_envs: int = 2
    episodes_per_epoch: int = 100
    test_episodes: int = 20
    epochs: int = 50
    normalize: bool = True  # running mean/std of observations and goals (clip 5)
    noise_std: float | None = None  # Gaussian action noise
    # `--smoke`: a schedule of seconds that still runs every code path (updates included)
    smoke: dict = field(default_factory=lambda: {"epochs": 2, "episodes_per_epoch": 4, "test_episodes": 2})


_CONTINUOUS = dict(
    learning_rate=1e-3,
    buffer_size=1_000_000,
    batch_size=256,
    tau=0.05,  # polyak 0.95
    gamma=0.98,  # 1 - 1/T
    learning_starts=0,
    train_freq=(50, "step"),  # a cycle: 2 parallel episodes of 50 steps ...
    gradient_steps=40,  # ... then 40 batches
    policy_kwargs={"net_arch": [256, 256, 256]},
)

ALGOS: dict[str, AlgoSpec] = {
    a.name: a
    for a in (
        AlgoSpec("ddpg", "DDPG", StatsCompanionDDPG, False,
                 dict(_CONTINUOUS, random_eps=0.3, action_l2=1.0, clip_return=True), noise_std=0.2),
        AlgoSpec("td3", "TD3", StatsTD3, False, dict(_CONTINUOUS), noise_std=0.2),
        AlgoSpec("sac", "SAC", StatsSAC, False, dict(_CONTINUOUS)),
        AlgoSpec(
            "dqn", "DQN", StatsCompanionDQN, True,
            dict(
                learning_rate=1e-3, buffer_size=50_000, batch_size=32, gamma=0.98,
                exploration_fraction=0.1, exploration_final_eps=0.02, planned_total_steps=200_000,
                learning_starts=1000, target_update_interval=500, train_freq=1, gradient_steps=1,
                policy_kwargs={"net_arch": [32, 32]},
            ),
            n_envs=1, episodes_per_epoch=20, test_episodes=10, epochs=200, normalize=False,  # 200 x 20 x 50 = 200k steps
            smoke={"epochs": 2, "episodes_per_epoch": 10, "test_episodes": 2,
                   "hyperparameters": {"learning_starts": 100}},
        ),
    )
}


_SET_BY_THE_RUN = {"self", "policy", "env", "replay_buffer_class", "replay_buffer_kwargs", "seed", "device",
                   "verbose", "_init_setup_model", "tensorboard_log", "supported_action_spaces"}


def check_overrides(method: Method, algo: AlgoSpec, hyperparameters: dict) -> None:
    """One-line errors for an override the algorithm (NAME) or the method's buffer (replay.NAME) does not take."""
    algo_overrides, _ = split_replay_options(method, hyperparameters)
    valid = sorted(_init_parameters(algo.cls) - _SET_BY_THE_RUN)
    unknown = sorted(set(algo_overrides) - set(valid))
    if unknown:
        raise ValueError(f"unknown hyperparameter {', '.join(unknown)} for algo {algo.name}; choose from "
                         f"{', '.join(valid)}, or replay.NAME for a replay buffer option")


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}")
    return METHODS[name]


def get_algo(name: str) -> AlgoSpec:
    if name not in ALGOS:
        raise ValueError(f"unknown algo {name!r}; choose one of {', '.join(ALGOS)}")
    return ALGOS[name]


def default_algo(discrete: bool) -> str:
    return "dqn" if discrete else "ddpg"
