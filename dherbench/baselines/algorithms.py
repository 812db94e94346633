"""The learning algorithms, as small subclasses of stable-baselines3's.

Only what the companion code (OpenAI Baselines HER, 0.1.5) does differently
from stock SB3 is changed; everything else is SB3's own code path:

- ``CompanionDDPG``: random_eps exploration on top of Gaussian noise; an
  action L2 penalty in the actor loss; target Q clipped to [-1/(1-gamma), 0];
  the target networks updated once per ``train`` call (once per cycle, after
  the cycle's batches) instead of after every batch. Its one update path does
  the same float operations as a plain write-up through SB3's policy calls with
  torch's Adam (``tests/oracles.py``), bit for bit (``tests/test_exactness.py``),
  with less work around them (``train``, ``FlatAdam``).
  ``next_goal`` picks the goal the critic's target gives the next state:
  ``"next"`` (default; the paper stores (s_t|g_t, a_t, r_t, s_{t+1}|g_{t+1}),
  Algorithm 1) or ``"current"`` (the companion code's DDPG evaluates o_{t+1}
  with g_t). With ``"next"`` the update is bit for bit what it was before.
  The DDPG family also updates a Baselines HER normaliser per stored episode
  batch (``normalizer.EpisodeBatchNormalizer``; nothing without one).
- ``CompanionDQN``: the exploration schedule runs over the run's planned total
  steps, not over one ``learn`` call, so training in epochs (one ``learn`` per
  epoch, as the train loop does) keeps the companion code's schedule; and
  ``double_q`` (OpenAI Baselines' deepq, which the companion code trains
  with, uses double Q-learning by default; SB3's DQN does not): the next
  action is the online network's argmax, valued by the target network.
  ``double_q=False`` is SB3's own ``train``, untouched. ``td_loss`` picks the
  TD loss: ``"huber"`` (default; Baselines deepq's, delta 1, which the
  companion trains with, and SB3's) or ``"squared"`` (the mean squared TD
  error). Under the companion's gamma 1.0 the Huber loss lets Dy-Snake's Q
  drift down without bound and DQN does not learn the task; the squared loss
  keeps Q bounded (``benchmarks/snake_q_drift.py``), and on the companion's
  20 x 20 grid DQN then learns (``benchmarks/snake_geometry.py``). The paper
  does not say which loss its DQN curve was trained with.
- ``FlushesSubnormals``: ``flush_subnormals=True`` runs every optimiser
  step with subnormal floats flushed to zero (``subnormals``), for CPUs slow
  on subnormal arithmetic; off by default. (The late epochs' slowdown on this
  machine is torch's sqrt, which ``FlatAdam.floor_sqrt`` removes exactly.)
- ``StopsBetweenRollouts``: lets the train loop end ``learn`` after a given
  episode, once its last transition is stored and trained on (SB3's own way,
  a callback's ``on_step`` returning False, drops the transition it has seen).
"""

from __future__ import annotations

import operator

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import DDPG, DQN, SAC, TD3
from stable_baselines3.common.torch_layers import CombinedExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import RolloutReturn
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.td3.policies import MultiInputPolicy

from ..seam import sb3, torch_optim
from . import methods
from .flat_adam import FlatAdam
from .normalizer import EpisodeBatchNormalizer
from .subnormals import flush_subnormals_in_steps

torch_optim.skip_dynamo_import()  # every model built from here makes optimisers (seam.torch_optim)

NEXT_GOALS = methods.ALGOS["ddpg"].choices["next_goal"].values  # CompanionDDPG(next_goal=...)
# CompanionDQN(td_loss=...): each of methods.TD_LOSSES, the registry's names, and its loss function
TD_LOSSES = dict(zip(methods.TD_LOSSES, (F.smooth_l1_loss, F.mse_loss), strict=True))


class ModeCachedMultiInputPolicy(MultiInputPolicy):
    """SB3's TD3/DDPG ``MultiInputPolicy``, with the same actions computed with less work (exact).

    - ``set_training_mode`` skips a no-op: ``predict`` calls it on every env
      step, and it walks every submodule of the actor and critic to set a flag
      already set (~0.5 ms a step); there is no dropout or batch norm, so the
      mode changes no value either way.
    - ``predict`` on a batch of Dict observations whose features extractor is
      SB3's flatten-and-concatenate builds the features in one numpy step and
      runs the actor's head on them: the same float32 inputs and network calls
      as SB3's path (which converts, checks and flattens key by key), about
      0.14 ms less per call. Anything else takes SB3's own ``predict``.
    """

    def set_training_mode(self, mode: bool) -> None:
        if self.training == mode and self.actor.training == mode and self.critic.training == mode:
            return
        super().set_training_mode(mode)

    def _flat_features(self, observation) -> np.ndarray | None:
        """The actor's input features as float32 numpy, or None where the lean path does not apply."""
        extractor = self.actor.features_extractor
        if not isinstance(observation, dict) or type(extractor) is not CombinedExtractor:
            return None
        spaces_ = self.observation_space.spaces
        if observation.keys() != spaces_.keys() or \
                not all(type(e) is th.nn.Flatten for e in extractor.extractors.values()):
            return None
        parts = []
        for key in extractor.extractors:  # CombinedExtractor's concatenation order
            value, space = observation[key], spaces_[key]
            if not isinstance(value, np.ndarray) or not isinstance(space, spaces.Box) \
                    or value.shape[1:] != space.shape or value.ndim != len(space.shape) + 1:
                return None
            parts.append(value.reshape(len(value), -1))
        return np.concatenate(parts, axis=1).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        features = self._flat_features(observation)
        if features is None:
            return super().predict(observation, state, episode_start, deterministic)
        self.set_training_mode(False)
        with th.no_grad():
            actions = self.actor.mu(th.from_numpy(features)).numpy()
        actions = actions.reshape((-1, *self.action_space.shape))
        if self.squash_output:
            actions = self.unscale_action(actions)
        else:
            actions = np.clip(actions, self.action_space.low, self.action_space.high)
        return actions, state


class CompanionDDPG(DDPG):
    """DDPG as the companion code trains it (see module docstring)."""

    policy_aliases = {**DDPG.policy_aliases, "MultiInputPolicy": ModeCachedMultiInputPolicy}

    def __init__(self, *args, random_eps: float = 0.3, action_l2: float = 1.0, clip_return: bool = True,
                 next_goal: str = "next", **kwargs):
        self.random_eps = float(random_eps)
        self.action_l2 = float(action_l2)
        self.clip_return = bool(clip_return)
        if next_goal not in NEXT_GOALS:
            raise ValueError(f"unknown next_goal {next_goal!r}; choose one of {', '.join(NEXT_GOALS)}")
        self.next_goal = next_goal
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

    def _setup_model(self) -> None:
        super()._setup_model()
        if self._plain_adam():
            for net in (self.actor, self.critic):
                group = net.optimizer.param_groups[0]
                net.optimizer = FlatAdam(net.parameters(), lr=group["lr"], betas=group["betas"], eps=group["eps"])

    def _plain_adam(self) -> bool:
        """torch's plain Adam (no extra options) on nets whose every parameter gets a gradient each update:
        ``FlatAdam`` computes the same numbers faster (``flat_adam``)."""
        return self.policy.optimizer_class is th.optim.Adam and set(self.policy.optimizer_kwargs) <= {"betas", "eps"} \
            and self._shared_features()

    def _shared_features(self) -> bool:
        """Whether actor, critic and their targets may share one features tensor per batch.

        Exact when every features extractor is a parameter-free flatten/concatenate
        (SB3's default for Box and Dict observations): they all compute the same
        function of the same observation. Otherwise each network extracts its own.
        """
        extractors = [m.features_extractor for m in (self.actor, self.actor_target, self.critic, self.critic_target)]
        return all(type(e) in (CombinedExtractor, FlattenExtractor) for e in extractors) \
            and all(not any(True for _ in e.parameters()) for e in extractors)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """The companion code's DDPG update: ``gradient_steps`` batches, then one target update.

        Per batch: critic to the clipped one-step target, then actor on
        -Q(s, pi(s)) + action_l2 * mean(pi(s)^2). The same float operations as
        the plain write-up through SB3's policy calls (``tests/oracles.py``, which
        ``tests/test_exactness.py`` holds this against), with less work around them:

        - with parameter-free extractors the observation features are built once
          per batch for obs and once for next_obs, not once per network call;
        - the actor loss is back-propagated into the actor's parameters only
          (``backward(inputs=...)``); the plain version also accumulates gradients
          into the critic's, which its next ``zero_grad`` throws away unused;
        - losses are kept as tensors and read once at the end.
        """
        self.policy.set_training_mode(True)
        sb3.update_learning_rate(self, [self.actor.optimizer, self.critic.optimizer])
        clip_low = -1.0 / (1.0 - self.gamma)
        actor, critic, actor_target, critic_target = self.actor, self.critic, self.actor_target, self.critic_target
        q_net, q_target = critic.q_networks[0], critic_target.q_networks[0]
        shared = self._shared_features()
        actor_params = list(actor.parameters())
        critic_losses, actor_losses = [], []
        for _ in range(gradient_steps):
            sb3.count_update(self)
            data = self.replay_buffer.sample(batch_size, env=sb3.vec_normalize_env(self))
            features = actor.extract_features(data.observations, actor.features_extractor)
            critic_features = features if shared else critic.extract_features(data.observations,
                                                                                critic.features_extractor)
            next_observations = data.next_observations
            if self.next_goal == "current":  # the companion code's target: o_{t+1} with g_t
                next_observations = {**next_observations, "desired_goal": data.observations["desired_goal"]}
            with th.no_grad():
                next_features = actor_target.extract_features(next_observations, actor_target.features_extractor)
                next_actions = actor_target.mu(next_features)
                if not shared:
                    next_features = critic_target.extract_features(next_observations,
                                                                   critic_target.features_extractor)
                next_q = q_target(th.cat([next_features, next_actions], dim=1))
                target_q = data.rewards + (1 - data.dones) * self.gamma * next_q
                if self.clip_return:
                    target_q = target_q.clamp(clip_low, 0.0)
            current_q = q_net(th.cat([critic_features, data.actions], dim=1))
            critic_loss = F.mse_loss(current_q, target_q)
            critic.optimizer.zero_grad()
            critic_loss.backward()
            critic.optimizer.step()

            pi = actor.mu(features)
            actor_loss = -q_net(th.cat([critic_features.detach(), pi], dim=1)).mean()
            actor_loss = actor_loss + self.action_l2 * pi.pow(2).mean()
            actor.optimizer.zero_grad()
            actor_loss.backward(inputs=actor_params)
            actor.optimizer.step()

            critic_losses.append(critic_loss.detach())
            actor_losses.append(actor_loss.detach())
        # once per cycle, as the companion code does
        polyak_update(critic.parameters(), critic_target.parameters(), self.tau)
        polyak_update(actor.parameters(), actor_target.parameters(), self.tau)
        # float32 losses to python floats, then the mean in float64: as ``.item()`` + np.mean
        critic_losses = th.stack(critic_losses).tolist() if critic_losses else []
        actor_losses = th.stack(actor_losses).tolist() if actor_losses else []
        self.logger.record("train/n_updates", sb3.n_updates(self), exclude="tensorboard")
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))
        self.logger.record("train/actor_loss", float(np.mean(actor_losses)))


class CompanionDQN(DQN):
    """DQN whose epsilon schedule spans ``planned_total_steps`` across many ``learn`` calls,
    with Baselines' double Q-learning (``double_q``) and the TD loss (``td_loss``) as options
    (module docstring)."""

    def __init__(self, *args, planned_total_steps: int = 200_000, double_q: bool = False, td_loss: str = "huber",
                 **kwargs):
        if td_loss not in TD_LOSSES:
            raise ValueError(f"unknown td_loss {td_loss!r}; choose one of {', '.join(TD_LOSSES)}")
        self.planned_total_steps = int(planned_total_steps)
        self.double_q = bool(double_q)
        self.td_loss = td_loss
        super().__init__(*args, **kwargs)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """SB3's update; with ``double_q`` its target uses the online net's greedy next action,
        and ``td_loss`` picks the loss on the TD error."""
        if not self.double_q and self.td_loss == "huber":
            return super().train(gradient_steps, batch_size)
        loss_function = TD_LOSSES[self.td_loss]
        self.policy.set_training_mode(True)
        sb3.update_learning_rate(self, self.policy.optimizer)
        losses = []
        for _ in range(gradient_steps):
            data = self.replay_buffer.sample(batch_size, env=sb3.vec_normalize_env(self))
            discounts = data.discounts if data.discounts is not None else self.gamma
            with th.no_grad():
                target_values = self.q_net_target(data.next_observations)
                if self.double_q:
                    next_actions = self.q_net(data.next_observations).argmax(dim=1, keepdim=True)
                    next_q = th.gather(target_values, dim=1, index=next_actions)
                else:  # SB3's own target: the target net's max
                    next_q = target_values.max(dim=1).values.reshape(-1, 1)
                target_q = data.rewards + (1 - data.dones) * discounts * next_q
            current_q = th.gather(self.q_net(data.observations), dim=1, index=data.actions.long())
            loss = loss_function(current_q, target_q)
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
            sb3.count_update(self)
        self.logger.record("train/n_updates", sb3.n_updates(self), exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))

    def _on_step(self) -> None:
        super()._on_step()
        progress_remaining = 1.0 - min(1.0, self.num_timesteps / self.planned_total_steps)
        self.exploration_rate = self.exploration_schedule(progress_remaining)


class FlushesSubnormals:
    """``flush_subnormals``: every optimiser the model trains with steps with subnormals flushed to zero.

    The optimisers are the ones SB3 saves with the model (actor, critic, Q
    network, SAC's entropy coefficient), found once the model is set up (after
    ``CompanionDDPG`` has put ``FlatAdam`` in). Mixed in first, before the algorithm.
    """

    def __init__(self, *args, flush_subnormals: bool = False, **kwargs):
        self.flush_subnormals = bool(flush_subnormals)
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.flush_subnormals:
            for optimizer in self.optimizers():
                flush_subnormals_in_steps(optimizer)

    def optimizers(self) -> list[th.optim.Optimizer]:
        names = self._get_torch_save_params()[0]
        found = [operator.attrgetter(name)(self) for name in names]
        return [o for o in found if isinstance(o, th.optim.Optimizer)]


class StopsBetweenRollouts:
    """Ends ``learn`` at the next rollout boundary once ``stop_collecting`` was called.

    SB3 stops a ``learn`` call when a callback's ``on_step`` returns False, but it
    asks before storing the step the callback has just seen: the step is taken,
    counted and lost, and an episode buffer keeps that episode open. Called from
    ``on_step`` instead, ``stop_collecting`` lets the rollout finish as usual (the
    step stored, DQN's target clock and epsilon advanced, the rollout's gradient
    steps run) and ends ``learn`` before the next rollout takes a step. With
    DQN's one-step rollouts that is right after the step that asked. Each
    ``learn`` call starts with no stop pending. Mixed in before the algorithm.
    """

    _stop_pending = False

    def stop_collecting(self) -> None:
        self._stop_pending = True

    def learn(self, *args, **kwargs):
        self._stop_pending = False
        try:
            return super().learn(*args, **kwargs)
        finally:
            self._stop_pending = False

    def collect_rollouts(self, env, callback, *args, **kwargs) -> RolloutReturn:
        if self._stop_pending:
            return RolloutReturn(0, 0, continue_training=False)
        return super().collect_rollouts(env, callback, *args, **kwargs)


class RecordsTrainStats:
    """Keeps the losses each ``train`` call logs, so an epoch can report their mean.

    SB3 writes them to its logger and forgets; mixed in before the algorithm.
    """

    LOSS_KEYS = {"critic_loss": ("train/critic_loss", "train/loss"), "actor_loss": ("train/actor_loss",)}

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        super().train(gradient_steps, batch_size)
        self.record_losses()

    def record_losses(self) -> None:
        """Keep the losses the last ``train`` call logged."""
        values = sb3.logged_values(self.logger)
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


class StatsTD3(FlushesSubnormals, StopsBetweenRollouts, RecordsTrainStats, EpisodeBatchNormalizer, TD3):
    pass


class StatsSAC(FlushesSubnormals, StopsBetweenRollouts, RecordsTrainStats, EpisodeBatchNormalizer, SAC):
    pass


class StatsCompanionDDPG(FlushesSubnormals, StopsBetweenRollouts, RecordsTrainStats, EpisodeBatchNormalizer,
                         CompanionDDPG):
    pass


class StatsCompanionDQN(FlushesSubnormals, StopsBetweenRollouts, RecordsTrainStats, CompanionDQN):
    pass
