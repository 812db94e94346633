"""The learning algorithms, as small subclasses of stable-baselines3's.

Only what the companion code (OpenAI Baselines HER, 0.1.5) does differently
from stock SB3 is changed; everything else is SB3's own code path:

- ``CompanionDDPG``: random_eps exploration on top of Gaussian noise; an
  action L2 penalty in the actor loss; target Q clipped to [-1/(1-gamma), 0];
  the target networks updated once per ``train`` call (once per cycle, after
  the cycle's batches) instead of after every batch.
- ``CompanionDQN``: the exploration schedule runs over the run's planned total
  steps, not over one ``learn`` call, so training in epochs (one ``learn`` per
  epoch, as the train loop does) keeps the companion code's schedule.
"""

from __future__ import annotations

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import DDPG, DQN
from stable_baselines3.common.utils import polyak_update


class CompanionDDPG(DDPG):
    """DDPG as the companion code trains it (see module docstring)."""

    def __init__(self, *args, random_eps: float = 0.3, action_l2: float = 1.0, clip_return: bool = True, **kwargs):
        self.random_eps = float(random_eps)
        self.action_l2 = float(action_l2)
        self.clip_return = bool(clip_return)
        super().__init__(*args, **kwargs)

    def _sample_action(self, learning_starts, action_noise=None, n_envs=1):
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        explore = np.random.uniform(size=n_envs) < self.random_eps
        if explore.any():
            uniform = np.random.uniform(-1.0, 1.0, size=(int(explore.sum()),) + buffer_action.shape[1:])
            buffer_action = buffer_action.copy()
            buffer_action[explore] = uniform.astype(buffer_action.dtype)
            action = self.policy.unscale_action(buffer_action)
        return action, buffer_action

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        clip_low = -1.0 / (1.0 - self.gamma)
        critic_losses, actor_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            with th.no_grad():
                next_actions = self.actor_target(data.next_observations)
                next_q = self.critic_target(data.next_observations, next_actions)[0]
                target_q = data.rewards + (1 - data.dones) * self.gamma * next_q
                if self.clip_return:
                    target_q = target_q.clamp(clip_low, 0.0)
            current_q = self.critic(data.observations, data.actions)[0]
            critic_loss = F.mse_loss(current_q, target_q)
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            pi = self.actor(data.observations)
            actor_loss = -self.critic.q1_forward(data.observations, pi).mean()
            actor_loss = actor_loss + self.action_l2 * pi.pow(2).mean()
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
            self.actor.optimizer.step()

            critic_losses.append(critic_loss.item())
            actor_losses.append(actor_loss.item())
        # once per cycle, as the companion code does
        polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
        polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))
        self.logger.record("train/actor_loss", float(np.mean(actor_losses)))


class CompanionDQN(DQN):
    """DQN whose epsilon schedule spans ``planned_total_steps`` across many ``learn`` calls."""

    def __init__(self, *args, planned_total_steps: int = 200_000, **kwargs):
        self.planned_total_steps = int(planned_total_steps)
        super().__init__(*args, **kwargs)

    def _on_step(self) -> None:
        super()._on_step()
        progress_remaining = 1.0 - min(1.0, self.num_timesteps / self.planned_total_steps)
        self.exploration_rate = self.exploration_schedule(progress_remaining)


class RecordsTrainStats:
    """Keeps the losses each ``train`` call logs, so an epoch can report their mean.

    SB3 writes them to its logger and forgets; mixed in before the algorithm.
    """

    LOSS_KEYS = {"critic_loss": ("train/critic_loss", "train/loss"), "actor_loss": ("train/actor_loss",)}

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        super().train(gradient_steps, batch_size)
        values = self.logger.name_to_value
        stats = getattr(self, "_train_stats", None)
        if stats is None:
            stats = self._train_stats = {name: [] for name in self.LOSS_KEYS}
        for name, keys in self.LOSS_KEYS.items():
            found = [values[k] for k in keys if k in values]
            stats[name].append(float(found[0]) if found else float("nan"))

    def pop_train_stats(self) -> dict[str, float]:
        """Mean of each loss since the last call (NaN if no update ran)."""
        stats = getattr(self, "_train_stats", None) or {name: [] for name in self.LOSS_KEYS}
        self._train_stats = {name: [] for name in self.LOSS_KEYS}
        return {name: float(np.mean(v)) if v else float("nan") for name, v in stats.items()}
