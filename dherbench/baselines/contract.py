"""What every dherbench replay buffer takes and reports, so the train loop never asks which one it has.

A buffer is built by SB3 (``replay_buffer_class=``, ``replay_buffer_kwargs=``)
from the method's own options plus the facts of the task it trains on, given
as keyword arguments with defaults so that a plain SB3 user can leave them out:

- ``distance_threshold``: the task's success tolerance (0 on a grid);
- ``terminal_on_success``: whether the task's episodes end on success, so a
  relabelled or assembled success must be stored as terminal;
- ``seed``: the run's seed, for a buffer that draws from a generator of its own.

After each epoch the train loop calls ``epoch_metrics()`` and stores what it
returns in that epoch's metrics row (``experiment.store`` declares the columns).
``normalizer_sample(rows, envs)`` gives the raw observations (goals relabelled
by the buffer's own strategy) that Baselines HER's normaliser learns from
(``normalizer``).
"""

from __future__ import annotations

from stable_baselines3.common.buffers import DictReplayBuffer

TASK_FACTS = ("distance_threshold", "terminal_on_success", "seed")


class TaskFacts:
    """Mixin: keeps the task facts and reports no per-epoch metrics unless a buffer overrides it."""

    def _keep_task_facts(self, distance_threshold: float, terminal_on_success: bool, seed: int | None) -> None:
        self.distance_threshold = float(distance_threshold)
        self.terminal_on_success = bool(terminal_on_success)
        self.seed = None if seed is None else int(seed)

    def epoch_metrics(self) -> dict[str, float]:
        """Metrics of this buffer since the last call (reset by the call)."""
        return {}

    def normalizer_sample(self, batch_indices, env_indices) -> dict:
        """Stored raw observations at these rows, goals as stored (Baselines DDPG without HER)."""
        return {k: v[batch_indices, env_indices] for k, v in self.observations.items()}


class PlainReplayBuffer(TaskFacts, DictReplayBuffer):
    """SB3's ``DictReplayBuffer`` under the task-facts contract: it relabels nothing, so it uses none of them."""

    def __init__(self, *args, distance_threshold: float = 0.01, terminal_on_success: bool = False,
                 seed: int | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self._keep_task_facts(distance_threshold, terminal_on_success, seed)
