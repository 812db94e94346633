"""What HER, HER+ and DHER share: a transition given new goals, its observations, reward and done flag.

Every relabelling path builds raw transitions with new goals through
``with_goals`` (which rewrites the observation where it holds the goal, through
the task's ``observation_for_goal``), scores them with the task's own reward
(``task_rewards``) and marks them done with ``relabelled_dones``;
``FastHerReplayBuffer._pack`` turns them into the batch SB3 expects.
"""

from __future__ import annotations

import numpy as np


def _task(buffer, method: str, *args):
    """The training task's ``method(*args)``, reached through the buffer's VecEnv (first env)."""
    return buffer.env.env_method(method, *args, indices=[0])[0]


def with_goals(buffer, obs: dict, next_obs: dict, goal: np.ndarray, next_goal: np.ndarray) -> None:
    """Put ``goal`` / ``next_goal`` in as the desired goals of ``obs`` / ``next_obs`` (in place),
    with each observation rebuilt for its new goal by the task (identity on the Fetch tasks)."""
    dtype = obs["desired_goal"].dtype
    obs["desired_goal"] = np.asarray(goal).astype(dtype, copy=False)
    next_obs["desired_goal"] = np.asarray(next_goal).astype(dtype, copy=False)
    if not _has_observation_hook(buffer):  # a goal env without the hook (stock Fetch): no goal in its observation
        return
    for part in (obs, next_obs):
        rebuilt = _task(buffer, "observation_for_goal", part["observation"], part["desired_goal"])
        part["observation"] = np.asarray(rebuilt, dtype=part["observation"].dtype)


def _has_observation_hook(buffer) -> bool:
    """Whether the training task states how its observation depends on the goal (every dherbench task does;
    other goal environments, e.g. gymnasium-robotics' Fetch tasks, keep the goal out of the observation)."""
    known = getattr(buffer, "_observation_hook", None)
    if known is None:
        known = buffer._observation_hook = bool(buffer.env.has_attr("observation_for_goal"))
    return known


def task_rewards(buffer, next_obs: dict[str, np.ndarray]) -> np.ndarray:
    """The task's own ``compute_reward`` on (next achieved goal, next desired goal)."""
    n = len(next_obs["achieved_goal"])
    rewards = _task(buffer, "compute_reward", next_obs["achieved_goal"], next_obs["desired_goal"], [{}] * n)
    return np.asarray(rewards, dtype=np.float32)


def relabelled_dones(buffer, next_obs: dict[str, np.ndarray], stored_dones: np.ndarray,
                     stored_goal: np.ndarray) -> np.ndarray:
    """Done flags of relabelled or assembled transitions, the same rule for HER, HER+ and DHER.

    On a task whose episodes end on success (``buffer.terminal_on_success``,
    Dy-Snake) a transition is done when it is a success *for its new goal*
    (the task's own ``compute_terminated``): reaching the goal is a terminal
    state of the task, and bootstrapping past it (SB3's HER keeps done = 0
    there) would value a success by steps the task never takes. A stored
    success read with a goal it misses is not terminal; a stored end that was
    no success (a time limit the buffer keeps as terminal, with
    ``handle_timeout_termination=False``) stays one. ``stored_goal`` is the next
    desired goal the transition was stored with. Elsewhere (the Fetch tasks)
    the stored flags stand (time limits are removed by the caller).
    """
    if not buffer.terminal_on_success:
        return stored_dones
    n = len(next_obs["achieved_goal"])
    achieved = next_obs["achieved_goal"]
    new = _task(buffer, "compute_terminated", achieved, next_obs["desired_goal"], [{}] * n)
    old = _task(buffer, "compute_terminated", achieved, stored_goal, [{}] * n)
    other_end = np.asarray(stored_dones).reshape(-1) * (1 - np.asarray(old, dtype=np.float64))
    dones = np.maximum(np.asarray(new, dtype=np.float64), other_end)
    return dones.astype(stored_dones.dtype).reshape(stored_dones.shape)
