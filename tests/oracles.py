"""Plain reference implementations that the product's faster paths are held against (bit for bit).

They live here, not in the product: the product has one update path and one
sampling path per buffer; these are the slow, obviously-right versions
written through SB3's own calls, used only by ``test_exactness.py``.
"""

from __future__ import annotations

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.utils import polyak_update

from dherbench.baselines.dher import DHERReplayBuffer
from dherbench.baselines.fast_buffer import FastHerReplayBuffer
from dherbench.baselines.herplus import HerPlusReplayBuffer


def to_samples(buffer, obs, next_obs, actions, rewards, dones, env=None) -> DictReplayBufferSamples:
    """Raw transitions normalised and converted part by part, as SB3's own sampling does."""
    return DictReplayBufferSamples(
        observations={k: buffer.to_torch(v) for k, v in buffer._normalize_obs(obs, env).items()},
        actions=buffer.to_torch(actions),
        next_observations={k: buffer.to_torch(v) for k, v in buffer._normalize_obs(next_obs, env).items()},
        dones=buffer.to_torch(dones).reshape(-1, 1),
        rewards=buffer.to_torch(buffer._normalize_reward(rewards.reshape(-1, 1), env)),
    )


class StockSamplingHer(FastHerReplayBuffer):
    """Our HER buffer sampled by SB3's own ``HerReplayBuffer.sample``."""

    sample = HerReplayBuffer.sample


class StockSamplingHerPlus(HerPlusReplayBuffer):
    """HER+ through SB3's own sampling, with the virtual part built from HER+'s relabelled goals."""

    sample = HerReplayBuffer.sample

    def _get_virtual_samples(self, batch_indices, env_indices, env=None):
        return to_samples(self, *self._virtual_raw(batch_indices, env_indices), env=env)


class PlainSamplingDHER(DHERReplayBuffer):
    """DHER sampling written plainly: per-batch flatnonzero, SB3's real samples, per-part tensors."""

    def sample(self, batch_size: int, env=None) -> DictReplayBufferSamples:
        matches = self.index.matches
        n_assembled = int(self.future_p * (1.0 - self.recent_success_rate) * batch_size) if len(matches) else 0
        self.samples_drawn += batch_size
        self.assembled_drawn += n_assembled
        valid = np.flatnonzero(self.ep_length > 0)
        chosen = np.random.choice(valid, size=batch_size - n_assembled, replace=True)
        real = self._get_real_samples(*np.unravel_index(chosen, self.ep_length.shape), env)
        if n_assembled == 0:
            return real
        rows = matches[np.random.randint(len(matches), size=n_assembled)]
        assembled = to_samples(self, *self.assemble(rows), env=env)
        return DictReplayBufferSamples(
            observations={k: th.cat((v, assembled.observations[k])) for k, v in real.observations.items()},
            actions=th.cat((real.actions, assembled.actions)),
            next_observations={k: th.cat((v, assembled.next_observations[k]))
                               for k, v in real.next_observations.items()},
            dones=th.cat((real.dones, assembled.dones)),
            rewards=th.cat((real.rewards, assembled.rewards)),
        )


REFERENCE_SAMPLING = {"her": StockSamplingHer, "herplus": StockSamplingHerPlus, "dher": PlainSamplingDHER}


def plain_ddpg_train(model, gradient_steps: int, batch_size: int) -> None:
    """``CompanionDDPG.train`` written plainly through SB3's policy calls (torch's Adam expected)."""
    model.policy.set_training_mode(True)
    model._update_learning_rate([model.actor.optimizer, model.critic.optimizer])
    clip_low = -1.0 / (1.0 - model.gamma)
    critic_losses, actor_losses = [], []
    for _ in range(gradient_steps):
        model._n_updates += 1
        data = model.replay_buffer.sample(batch_size, env=model._vec_normalize_env)
        with th.no_grad():
            next_actions = model.actor_target(data.next_observations)
            next_q = model.critic_target(data.next_observations, next_actions)[0]
            target_q = data.rewards + (1 - data.dones) * model.gamma * next_q
            if model.clip_return:
                target_q = target_q.clamp(clip_low, 0.0)
        current_q = model.critic(data.observations, data.actions)[0]
        critic_loss = F.mse_loss(current_q, target_q)
        model.critic.optimizer.zero_grad()
        critic_loss.backward()
        model.critic.optimizer.step()

        pi = model.actor(data.observations)
        actor_loss = -model.critic.q1_forward(data.observations, pi).mean()
        actor_loss = actor_loss + model.action_l2 * pi.pow(2).mean()
        model.actor.optimizer.zero_grad()
        actor_loss.backward()
        model.actor.optimizer.step()

        critic_losses.append(critic_loss.item())
        actor_losses.append(actor_loss.item())
    polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
    polyak_update(model.actor.parameters(), model.actor_target.parameters(), model.tau)
    model.logger.record("train/n_updates", model._n_updates, exclude="tensorboard")
    model.logger.record("train/critic_loss", float(np.mean(critic_losses)))
    model.logger.record("train/actor_loss", float(np.mean(actor_losses)))


def use_torch_adam(model) -> None:
    """Replace the model's optimisers with torch's own Adam (same settings), as plain SB3 builds them."""
    for net in (model.actor, model.critic):
        group = net.optimizer.param_groups[0]
        net.optimizer = th.optim.Adam(net.parameters(), lr=group["lr"], betas=group["betas"], eps=group["eps"])


class CompanionStoreEpisode:
    """The companion DDPG buffer's three dicts, read straight off its ``store_episode``
    (mengf1/DHER, dher/dher/ddpg_dher/dher_replay_buffer.py), with episodes in numbered slots as there.

    ``store(slots, achieved, desired)`` stores one batch (the episodes that ended together) into ``slots``:
    a slot that held an episode first has that episode's entries deleted where they are still the cell's,
    then every goal of the batch is written, then every step of the batch is matched. Slow and plain on
    purpose: the reference that ``companion_search.CompanionMatchIndex`` is held against.
    """

    def __init__(self):
        self.achieve_hash, self.desire_hash, self.inter_hash = {}, {}, {}
        self.held = {}  # slot -> (achieved, desired) of the episode it holds
        self.deleted = 0  # matches deleted along with an overwritten episode

    @staticmethod
    def key(point) -> str:
        return "%.2f,%.2f,%.2f" % (point[0], point[1], point[2])  # noqa: UP031  (the companion's own format)

    def store(self, slots, achieved, desired) -> None:
        for i in slots:
            if i not in self.held:
                continue
            old_achieved, old_desired = self.held[i]
            for j in range(len(old_achieved)):
                ac, de = self.key(old_achieved[j]), self.key(old_desired[j])
                if ac in self.achieve_hash and self.achieve_hash[ac] == (i, j):
                    del self.achieve_hash[ac]
                    if ac in self.inter_hash and self.inter_hash[ac][0] == i and self.inter_hash[ac][1] == j:
                        del self.inter_hash[ac]
                        self.deleted += 1
                if de in self.desire_hash and self.desire_hash[de] == (i, j):
                    del self.desire_hash[de]
                    if de in self.inter_hash and self.inter_hash[de][2] == i and self.inter_hash[de][3] == j:
                        del self.inter_hash[de]
                        self.deleted += 1
        for i, a, d in zip(slots, achieved, desired):
            self.held[i] = (a, d)
        for i in slots:
            a, d = self.held[i]
            for j in range(len(a)):
                self.achieve_hash[self.key(a[j])] = (i, j)
                self.desire_hash[self.key(d[j])] = (i, j)
        for i in slots:
            a, d = self.held[i]
            for j in range(len(a)):
                ac, de = self.key(a[j]), self.key(d[j])
                if ac in self.desire_hash and i != self.desire_hash[ac][0]:
                    self.inter_hash[ac] = (i, j, self.desire_hash[ac][0], self.desire_hash[ac][1])
                if de in self.achieve_hash and i != self.achieve_hash[de][0]:
                    self.inter_hash[de] = (self.achieve_hash[de][0], self.achieve_hash[de][1], i, j)

    def search_memory(self, failed_slots) -> list[tuple]:
        """``dher_sample.py``'s filter: the matches whose desired-side slot holds a failed episode."""
        return [match for match in self.inter_hash.values() if match[2] in failed_slots]
