"""The contract every dherbench task keeps, which the replay buffers and the train loop rely on.

A task is a Gymnasium goal environment (Dict observation with ``observation``,
``achieved_goal``, ``desired_goal``) whose desired goal moves. Beyond the goal
env API it states, as attributes:

- ``goal_law``: how the goal moves this episode (a ``laws`` object with
  ``forward`` and ``backward``); HER+ runs it backwards. Each step's
  ``info["goal_law"]`` carries the same object.
- ``distance_threshold``: the success tolerance (0 on a grid); reward,
  ``info["is_success"]`` and DHER's match search all use it.
- ``horizon``: the episode length in steps; the TimeLimit, the training
  schedule and the goal's path all follow it.
- ``terminates_on_success``: whether an episode ends when the goal is reached
  (Dy-Snake) or runs to the horizon (the Fetch tasks).

and as a method:

- ``observation_for_goal(observation, desired_goal)``: the observation as it
  would read with another desired goal, vectorised over a batch. Every
  relabelling path (HER, HER+, DHER) passes a replaced goal through it, so a
  relabelled sample never describes a goal its own observation denies.
  Identity where the observation holds no goal (the Fetch tasks,
  ``GoalFreeObservation``); Dy-Snake's observation holds the food cell.

``check_task`` verifies a built env against this contract
(``tests/test_tasks.py`` walks the registry with it).
"""

from __future__ import annotations

HORIZON = 50  # the companion code's T = 50 (its max_episode_steps); the paper states no horizon

CONTRACT = ("goal_law", "distance_threshold", "horizon", "terminates_on_success", "compute_reward",
            "observation_for_goal")
GOAL_KEYS = ("observation", "achieved_goal", "desired_goal")


class GoalFreeObservation:
    """Mixin for tasks whose observation holds no goal: ``observation_for_goal`` is the identity."""

    def observation_for_goal(self, observation, desired_goal):
        return observation


def check_task(env) -> None:
    """Raise ``TypeError`` naming what a task env lacks of the contract above."""
    env = getattr(env, "unwrapped", env)
    missing = [name for name in CONTRACT if not hasattr(env, name)]
    if missing:
        raise TypeError(f"{type(env).__name__} lacks {', '.join(missing)} of the dherbench task contract")
    keys = tuple(getattr(env.observation_space, "spaces", {}))
    if sorted(keys) != sorted(GOAL_KEYS):
        raise TypeError(f"{type(env).__name__}: observation keys {keys}, expected {GOAL_KEYS}")
