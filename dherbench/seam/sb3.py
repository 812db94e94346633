"""stable-baselines3's privates, named once (see ``dherbench.seam``).

Hook methods our subclasses override or call are checked on the classes at
import. Instance attributes exist only once an object is built; they are read
and written through the functions below, which turn an ``AttributeError``
into a one-line ``SeamError`` (and ``tests/test_library_privates.py`` builds the objects
to check every one of them).
"""

from __future__ import annotations

import warnings

import numpy as np
import stable_baselines3
from stable_baselines3 import DQN, HerReplayBuffer
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.her.goal_selection_strategy import KEY_TO_GOAL_STRATEGY, GoalSelectionStrategy

from . import check, missing_attribute

SUPPORTED = "2.9.x"  # the minor version the code and its exactness tests were written against
INSTALLED = stable_baselines3.__version__

# hooks our subclasses override (an override of a renamed hook would silently never run) ...
ALGORITHM_OVERRIDES = ("_sample_action", "_setup_model", "_store_transition", "collect_rollouts", "learn")
DQN_OVERRIDES = ("_on_step",)
HER_BUFFER_OVERRIDES = ("_compute_episode_length",)
VEC_NORMALIZE_OVERRIDES = ("_normalize_obs",)  # Baselines' normaliser clips before normalising
# ... and private methods we call (only through the functions below)
ALGORITHM_CALLS = ("_update_learning_rate",)
HER_BUFFER_CALLS = ("_sample_goals", "_normalize_obs", "_normalize_reward")
VEC_NORMALIZE_CALLS = ("_normalize_obs",)

# instance attributes (checked where used, and by tests/test_library_privates.py on built objects)
MODEL_COUNTERS = ("num_timesteps", "_n_updates", "_episode_num")
DQN_COUNTERS = ("_n_calls", "exploration_rate")  # DQN's target-update clock and epsilon
MODEL_STATE = ("_last_obs", "_last_original_obs", "_last_episode_starts", "_vec_normalize_env")
HER_BUFFER_STATE = ("_current_ep_start", "ep_start", "ep_length", "infos")
LOGGER_STATE = ("name_to_value",)

check("stable-baselines3", INSTALLED, SUPPORTED, OffPolicyAlgorithm, ALGORITHM_OVERRIDES + ALGORITHM_CALLS)
check("stable-baselines3", INSTALLED, SUPPORTED, DQN, DQN_OVERRIDES)
check("stable-baselines3", INSTALLED, SUPPORTED, HerReplayBuffer, HER_BUFFER_OVERRIDES + HER_BUFFER_CALLS)
check("stable-baselines3", INSTALLED, SUPPORTED, VecNormalize, VEC_NORMALIZE_CALLS + VEC_NORMALIZE_OVERRIDES)
if not INSTALLED.startswith(SUPPORTED.rstrip("x")):
    warnings.warn(f"stable-baselines3 {INSTALLED} is untested with dherbench (supported: {SUPPORTED}); "
                  "runs may not be bit-identical to stored ones", stacklevel=2)


def _get(owner: object, name: str):
    try:
        return getattr(owner, name)
    except AttributeError:
        raise missing_attribute("stable-baselines3", INSTALLED, SUPPORTED, owner, name) from None


# the algorithm ---------------------------------------------------------------------------------------------
def n_updates(model: OffPolicyAlgorithm) -> int:
    return int(_get(model, "_n_updates"))


def count_update(model: OffPolicyAlgorithm) -> int:
    """One more gradient step in SB3's own counter (logged, checkpointed); returns the new count."""
    model._n_updates = _get(model, "_n_updates") + 1
    return model._n_updates


def update_learning_rate(model: OffPolicyAlgorithm, optimizers) -> None:
    """Set the optimisers' learning rate from the model's schedule, as SB3's own ``train`` does first."""
    model._update_learning_rate(optimizers)


def vec_normalize_env(model: OffPolicyAlgorithm):
    """The VecNormalize the model samples through (None without one)."""
    return _get(model, "_vec_normalize_env")


def start_episodes(model: OffPolicyAlgorithm, obs, n_envs: int, original_obs=None) -> None:
    """Tell the collection loop that all ``n_envs`` envs have just been reset to ``obs``
    (``original_obs``: the unnormalised observation, where a VecNormalize is used)."""
    for name in MODEL_STATE[:3]:
        _get(model, name)
    model._last_obs = obs
    if original_obs is not None:
        model._last_original_obs = original_obs
    model._last_episode_starts = np.ones(n_envs, dtype=bool)


def counters(model: OffPolicyAlgorithm) -> dict:
    """SB3's progress counters (what a resumed run must continue from)."""
    names = MODEL_COUNTERS + (DQN_COUNTERS if isinstance(model, DQN) else ())
    return {name: _get(model, name) for name in names}


def set_counters(model: OffPolicyAlgorithm, values: dict) -> None:
    for name, value in values.items():
        _get(model, name)
        setattr(model, name, value)


def logged_values(logger: Logger) -> dict:
    """What ``logger.record`` collected since the last dump."""
    return _get(logger, "name_to_value")


def silent_logger() -> Logger:
    """A logger that writes nothing (SB3's default creates a temporary folder per run)."""
    return Logger(folder=None, output_formats=[])


# the HER buffer --------------------------------------------------------------------------------------------
def init_her_buffer_without_infos(buffer: HerReplayBuffer, buffer_size: int, observation_space, action_space, env,
                                  device, n_envs: int, optimize_memory_usage: bool, handle_timeout_termination: bool,
                                  n_sampled_goal: int, goal_selection_strategy) -> None:
    """``HerReplayBuffer.__init__`` (``copy_info_dict=False``) less its info-dict array, ``buffer.infos``.

    SB3 builds that array before it knows whether anything reads it: one dict per
    row and env, 2e6 dicts for a 1e6-row run (most of a second, ~90 MB), which a
    buffer that copies no info dicts then throws away. Everything else is set as
    SB3 2.9's constructor sets it (``tests/test_library_privates.py`` holds the two equal,
    attribute by attribute); the caller sets ``infos``.
    """
    DictReplayBuffer.__init__(buffer, buffer_size, observation_space, action_space, device=device, n_envs=n_envs,
                              optimize_memory_usage=optimize_memory_usage,
                              handle_timeout_termination=handle_timeout_termination)
    buffer.env = env
    buffer.copy_info_dict = False
    if isinstance(goal_selection_strategy, str):
        goal_selection_strategy = KEY_TO_GOAL_STRATEGY[goal_selection_strategy.lower()]
    if not isinstance(goal_selection_strategy, GoalSelectionStrategy):
        raise ValueError(f"invalid goal selection strategy {goal_selection_strategy!r}; choose one of "
                         f"{', '.join(KEY_TO_GOAL_STRATEGY)}")
    buffer.goal_selection_strategy = goal_selection_strategy
    buffer.n_sampled_goal = n_sampled_goal
    buffer.her_ratio = 1 - (1.0 / (n_sampled_goal + 1))
    buffer.ep_start = np.zeros((buffer.buffer_size, buffer.n_envs), dtype=np.int64)
    buffer.ep_length = np.zeros((buffer.buffer_size, buffer.n_envs), dtype=np.int64)
    buffer._current_ep_start = np.zeros(buffer.n_envs, dtype=np.int64)


def current_episode_starts(buffer: HerReplayBuffer):
    """Row where each env's episode in progress began."""
    return _get(buffer, "_current_ep_start")


def sample_her_goals(buffer: HerReplayBuffer, batch_indices, env_indices):
    """HER's goal selection ('future', 'final', 'episode') for stored transitions."""
    return buffer._sample_goals(batch_indices, env_indices)


def normalize_obs(buffer, obs: dict, env):
    return buffer._normalize_obs(obs, env)


def normalize_reward(buffer, reward, env):
    return buffer._normalize_reward(reward, env)


def normalize_with(env: VecNormalize, value, rms):
    """VecNormalize's element-wise normalisation of one key, without its dict deep copy."""
    return env._normalize_obs(value, rms)
