"""The six methods and the algorithms under them, as data.

A method is a replay strategy plus a reward type; an algorithm is an SB3 class
plus the companion code's hyperparameters and schedule. Grids and the CLI use
the names below; adding a method or an algorithm is one entry here (a new
replay buffer is one class keeping ``contract``'s constructor contract).
``algorithm_arguments`` and ``replay_options`` give every argument a run's
objects are built with, which is what a run's id covers (``experiment.config``).
"""

from __future__ import annotations

import copy
import inspect
from dataclasses import dataclass, field
from functools import cached_property
from importlib import import_module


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

@dataclass(frozen=True)
class Replay:
    """A replay buffer class and the method's choices for its options (the rest keep the class defaults).

    Every class keeps ``contract``'s constructor contract: the task facts
    (tolerance, ends-on-success, seed) come in as keyword arguments, and
    ``epoch_metrics()`` reports what it wants in each epoch's metrics row.
    """

    path: str  # "module:Class", imported when first needed (the registry itself stays free of torch)
    options: dict = field(default_factory=dict)

    @cached_property
    def cls(self) -> type:
        return load_class(self.path)


REPLAYS: dict[str, Replay] = {
    "plain": Replay("dherbench.baselines.contract:PlainReplayBuffer"),
    # stock SB3 HER sampling, exact speed-ups only (fast_buffer.py; same batches for the same seed)
    "her": Replay("dherbench.baselines.fast_buffer:FastHerReplayBuffer",
                  {"n_sampled_goal": 4, "goal_selection_strategy": "future"}),
    "herplus": Replay("dherbench.baselines.herplus:HerPlusReplayBuffer", {"n_sampled_goal": 4}),
    "dher": Replay("dherbench.baselines.dher:DHERReplayBuffer", {"future_p": 0.8}),
}


def load_class(path: str) -> type:
    module, _, name = path.partition(":")
    return getattr(import_module(module), name)

REPLAY_PREFIX = "replay."  # a hyperparameter named replay.NAME is the replay buffer's option NAME


def replay_option(name: str) -> str | None:
    """The replay buffer's option that the override ``name`` sets (``replay.NAME``: NAME); None where ``name`` is
    the algorithm's."""
    return name[len(REPLAY_PREFIX):] if name.startswith(REPLAY_PREFIX) else None


def split_replay(hyperparameters: dict) -> tuple[dict, dict]:
    """(the algorithm's overrides, the replay buffer's options by their own names), in the order given."""
    algorithm, replay = {}, {}
    for name, value in hyperparameters.items():
        option = replay_option(name)
        if option is None:
            algorithm[name] = value
        else:
            replay[option] = value
    return algorithm, replay


# what SB3 passes to the buffer itself (OffPolicyAlgorithm._setup_model, HerReplayBuffer's env)
_BUILT_BY_SB3 = {"self", "buffer_size", "observation_space", "action_space", "env", "device", "n_envs",
                 "optimize_memory_usage"}
REQUIRED = inspect.Parameter.empty


def init_defaults(cls: type, exclude: set[str] = frozenset()) -> dict[str, object]:
    """Keyword names ``cls(...)`` accepts and their defaults (``REQUIRED`` where none),
    following ``**kwargs`` up the class hierarchy; the nearest class's default wins."""
    names: dict[str, object] = {}
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        parameters = inspect.signature(klass.__init__).parameters.values()
        for p in parameters:
            if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL) and p.name not in exclude:
                names.setdefault(p.name, p.default)
        if not any(p.kind is p.VAR_KEYWORD for p in parameters):
            break
    return names


def replay_options(method: Method, task_facts: dict, overrides: dict, task_defaults: dict | None = None) -> dict:
    """Every option the method's buffer is built with: class defaults < method's < task facts
    < the task's own choices for this buffer (``TaskSpec.replay_defaults``) < overrides."""
    replay = REPLAYS[method.replay]
    options = {k: v for k, v in init_defaults(replay.cls, _BUILT_BY_SB3).items() if v is not REQUIRED}
    options.update(replay.options)
    options.update({k: v for k, v in task_facts.items() if k in options})
    options.update((task_defaults or {}).get(method.replay, {}))
    options.update(overrides)
    return copy.deepcopy(options)


def split_replay_options(method: Method, hyperparameters: dict) -> tuple[dict, dict]:
    """(the algorithm's hyperparameters, the replay buffer's ``replay.NAME`` options), names checked."""
    rest, options = split_replay(hyperparameters)
    if options:
        cls = REPLAYS[method.replay].cls
        valid = sorted(init_defaults(cls, _BUILT_BY_SB3))
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise ValueError(f"unknown replay option {', '.join(REPLAY_PREFIX + u for u in unknown)} for method "
                             f"{method.name} ({cls.__name__}); "
                             f"choose from {', '.join(REPLAY_PREFIX + v for v in valid)}")
        # a buffer names the values of its options that take only a few (``OPTION_CHOICES``; the first the default)
        for name, choices in getattr(cls, "OPTION_CHOICES", {}).items():
            if name in options and options[name] not in choices:
                raise ValueError(f"unknown {REPLAY_PREFIX}{name} {options[name]!r} for method {method.name}; "
                                 f"choose one of {', '.join(choices)}")
    return rest, options


@dataclass(frozen=True)
class Choice:
    """An algorithm argument that takes one of a few named values, and why it is a setting at all."""

    values: tuple[str, ...]  # the first is the default
    why: str


# DQN's TD loss (algorithms.CompanionDQN maps each to its function)
TD_LOSSES = ("huber", "squared")


@dataclass(frozen=True)
class AlgoSpec:
    """An SB3 class with its hyperparameters and the epoch schedule it trains on.

    ``n_envs`` episodes run in parallel; an epoch is ``episodes_per_epoch``
    training episodes followed by ``test_episodes`` deterministic ones.
    """

    name: str
    label: str
    path: str  # "module:Class" of the SB3 algorithm, imported when first needed
    discrete: bool
    hyperparameters: dict = field(default_factory=dict)
    n_envs: int = 2
    episodes_per_epoch: int = 100
    test_episodes: int = 20
    epochs: int = 50
    normalizer: dict | None = field(default_factory=lambda: dict(NORMALIZER))  # VecNormalize's arguments; None: off
    noise_std: float | None = None  # Gaussian action noise
    # a training cycle is one episode per env: train_freq = (horizon, "step") unless overridden
    cycle_per_episode: bool = True
    # `--smoke`: a schedule of seconds that still runs every code path (updates included)
    smoke: dict = field(default_factory=lambda: {"epochs": 2, "episodes_per_epoch": 4, "test_episodes": 2})
    # arguments with named values (checked when a run is resolved, listed by `dherbench algos`)
    choices: dict[str, Choice] = field(default_factory=dict)

    @cached_property
    def cls(self) -> type:
        return load_class(self.path)


# Baselines HER's normaliser: running mean/std of observations and goals, std floored at
# eps = 0.01 (here as variance 1e-4), clipped at 5; rewards are not normalised.
NORMALIZER = dict(norm_obs=True, norm_reward=False, clip_obs=5.0, epsilon=1e-4, gamma=0.98)

_CONTINUOUS = dict(
    learning_rate=1e-3,
    buffer_size=1_000_000,
    batch_size=256,
    tau=0.05,  # polyak 0.95
    gamma=0.98,  # 1 - 1/T
    learning_starts=0,
    train_freq=(50, "step"),  # a cycle: 2 parallel episodes of T = 50 steps (follows the task's horizon) ...
    gradient_steps=40,  # ... then 40 batches
    policy_kwargs={"net_arch": [256, 256, 256]},
)

ALGOS: dict[str, AlgoSpec] = {
    a.name: a
    for a in (
        AlgoSpec("ddpg", "DDPG", "dherbench.baselines.algorithms:StatsCompanionDDPG", False,
                 dict(_CONTINUOUS, random_eps=0.3, action_l2=1.0, clip_return=True), noise_std=0.2,
                 choices={"next_goal": Choice(("next", "current"),
                                              "the goal the critic's target gives s_{t+1}: g_{t+1} (the paper's "
                                              "Algorithm 1) or g_t (the companion code's DDPG)")}),
        AlgoSpec("td3", "TD3", "dherbench.baselines.algorithms:StatsTD3", False, dict(_CONTINUOUS), noise_std=0.2),
        AlgoSpec("sac", "SAC", "dherbench.baselines.algorithms:StatsSAC", False, dict(_CONTINUOUS)),
        AlgoSpec(
            "dqn", "DQN", "dherbench.baselines.algorithms:StatsCompanionDQN", True,
            # gamma 1.0 and double_q: OpenAI Baselines deepq's defaults, which the companion's
            # train_dysnake.py keeps (mengf1/DHER, dher/dher/dqn_dher/dher_deepq.py: learn(gamma=1.0), Baselines'
            # deepq.build_train, double_q on; docs/settings.md); SB3's own DQN: gamma 0.99, no double Q.
            # td_loss "huber": deepq's TD loss (and SB3's); "squared" keeps Dy-Snake's Q bounded
            # (algorithms.CompanionDQN; the paper does not say which it used).
            dict(
                learning_rate=1e-3, buffer_size=50_000, batch_size=32, gamma=1.0, double_q=True, td_loss="huber",
                exploration_fraction=0.1, exploration_final_eps=0.02, planned_total_steps=200_000,
                learning_starts=1000, target_update_interval=500, train_freq=1, gradient_steps=1,
                policy_kwargs={"net_arch": [32, 32]},
            ),
            # 200 x 20 x 50 = 200k steps
            n_envs=1, episodes_per_epoch=20, test_episodes=10, epochs=200, normalizer=None, cycle_per_episode=False,
            smoke={"epochs": 2, "episodes_per_epoch": 10, "test_episodes": 2,
                   "hyperparameters": {"learning_starts": 100}},
            choices={"td_loss": Choice(TD_LOSSES,
                                       "the TD loss: huber is Baselines deepq's, the companion's, under which "
                                       "Dy-Snake's Q drifts below every return (gamma 1.0) and DQN does not "
                                       "learn; squared keeps Q bounded, and on the companion's 20 x 20 grid DQN "
                                       "then learns (the paper does not say which it used)")},
        ),
    )
}


_SET_BY_THE_RUN = {"self", "policy", "env", "replay_buffer_class", "replay_buffer_kwargs", "seed", "device",
                   "verbose", "_init_setup_model", "tensorboard_log", "supported_action_spaces", "action_noise"}


def algorithm_arguments(algo: AlgoSpec, overrides: dict) -> dict:
    """Every argument the algorithm class is built with: class defaults < the spec's < overrides.

    What the run itself supplies (policy, env, replay buffer, seed, device,
    the action noise built from ``noise_std``) is not among them.
    """
    arguments = {k: v for k, v in init_defaults(algo.cls, _SET_BY_THE_RUN).items() if v is not REQUIRED}
    arguments.update(algo.hyperparameters)
    arguments.update(overrides)
    return copy.deepcopy(arguments)  # SB3 writes into some (DDPG adds n_critics to policy_kwargs)


def check_overrides(method: Method, algo: AlgoSpec, hyperparameters: dict) -> None:
    """One-line errors for an override the algorithm (NAME), the method's buffer (replay.NAME)
    or the run's learner settings (``learner.SETTINGS``) do not take."""
    from . import learner

    hyperparameters, settings = learner.split(hyperparameters)
    learner.check(algo, settings)
    algo_overrides, _ = split_replay_options(method, hyperparameters)
    class_defaults = init_defaults(algo.cls, _SET_BY_THE_RUN)
    valid = sorted(class_defaults)
    unknown = sorted(set(algo_overrides) - set(valid))
    if unknown:
        raise ValueError(f"unknown hyperparameter {', '.join(unknown)} for algo {algo.name}; choose from "
                         f"{', '.join(valid)}, a learner setting ({', '.join(learner.SETTINGS)}), "
                         f"or replay.NAME for a replay buffer option")
    defaults = {**class_defaults, **algo.hyperparameters}
    for name, value in algo_overrides.items():
        if isinstance(defaults.get(name), bool) and not isinstance(value, bool):
            raise ValueError(f"{name} is true or false, not {value!r}")
    for name, choice in algo.choices.items():
        if name in algo_overrides and algo_overrides[name] not in choice.values:
            raise ValueError(f"unknown {name} {algo_overrides[name]!r}; choose one of {', '.join(choice.values)}")


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}")
    return METHODS[name]


def get_algo(name: str) -> AlgoSpec:
    if name not in ALGOS:
        raise ValueError(f"unknown algo {name!r}; choose one of {', '.join(ALGOS)}")
    return ALGOS[name]
