"""One training run: build env and method, then per epoch collect, update, evaluate.

The epoch is the companion code's: ``episodes_per_epoch`` training episodes
(``n_envs`` in parallel; for DDPG 50 cycles of 2 episodes then 40 batches and
one target update), then ``test_episodes`` deterministic episodes. An episode
counts as a success if any of its steps succeeded (companion code); since a
caught goal freezes this is close to last-step success, which is reported too.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from ..baselines.dher import DHERReplayBuffer
from ..baselines.methods import ALGOS, METHODS, REPLAYS, replay_kwargs, split_replay_options
from ..environments import make_env
from ..environments.fetch import HORIZON
from . import checkpoint, store
from .config import RunConfig

EVAL_SEED_OFFSET = 1_000_003  # test episodes never reuse a training seed


class EpisodeStats(BaseCallback):
    """Counts finished training episodes and their any-step success; stops at a target."""

    def __init__(self, stop_after: int | None = None):
        super().__init__()
        self.stop_after = stop_after
        self.episodes = 0
        self.successes = 0
        self._hit = None

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        if self._hit is None:
            self._hit = np.zeros(len(dones), dtype=bool)
        self._hit |= np.array([bool(i.get("is_success", False)) for i in infos])
        for k in np.flatnonzero(dones):
            self.episodes += 1
            self.successes += int(self._hit[k])
            self._hit[k] = False
        return self.stop_after is None or self.episodes < self.stop_after


@dataclass
class Run:
    """Everything one run holds while it trains."""

    config: RunConfig
    model: object
    train_env: VecNormalize | DummyVecEnv
    eval_env: DummyVecEnv


def _env_factory(config: RunConfig, reward_type: str) -> Callable:
    kwargs = dict(config.env_kwargs)
    kwargs.update(velocity=config.velocity, reward_type=reward_type)
    return lambda: make_env(config.task, **kwargs)


def build_run(config: RunConfig) -> Run:
    """Model, training env and test env for a resolved config, seeded."""
    config = config.resolved()
    th.set_num_threads(1)
    set_random_seed(config.seed)
    method, algo = METHODS[config.method], ALGOS[config.algo]

    train_env = DummyVecEnv([_env_factory(config, method.reward_type)] * algo.n_envs)
    if algo.normalize:
        # Baselines' normaliser: std floored at eps = 0.01 (here as variance 1e-4), clip 5.
        train_env = VecNormalize(train_env, norm_obs=True, norm_reward=False, clip_obs=5.0, epsilon=1e-4,
                                 gamma=0.98)
    eval_env = DummyVecEnv([_env_factory(config, "sparse")] * algo.n_envs)

    hyper = dict(algo.hyperparameters)
    overrides, replay_options = split_replay_options(method, dict(config.hyperparameters))
    hyper.update(overrides)
    if "planned_total_steps" in hyper and "planned_total_steps" not in dict(config.hyperparameters):
        hyper["planned_total_steps"] = config.epochs * config.episodes_per_epoch * HORIZON
    if algo.noise_std is not None:
        n_actions = int(np.prod(train_env.action_space.shape))
        hyper["action_noise"] = NormalActionNoise(np.zeros(n_actions), np.full(n_actions, algo.noise_std))
    buffer_cls, _ = REPLAYS[method.replay]
    threshold = train_env.get_attr("distance_threshold", [0])[0]
    terminal = bool(train_env.get_attr("terminates_on_success", [0])[0])
    model = algo.cls(
        "MultiInputPolicy",
        train_env,
        replay_buffer_class=buffer_cls,
        replay_buffer_kwargs={**replay_kwargs(method, threshold, terminal, config.seed), **replay_options},
        seed=config.seed,
        device="cpu",
        verbose=0,
        **hyper,
    )
    model.set_logger(Logger(folder=None, output_formats=[]))  # else learn() makes an empty /tmp/SB3-<time>/
    return Run(config, model, train_env, eval_env)


def epoch_seed(config: RunConfig, epoch: int, offset: int = 0) -> int:
    return (config.seed * 100_003 + epoch * 1_009 + offset) % 2**31


def begin_epoch(run: Run, epoch: int) -> None:
    """Start every training env afresh from a seed of this epoch's own.

    An epoch ends where episodes end, so this loses no experience; it makes the
    envs' state a function of (seed, epoch), which is what lets a killed run
    resume without saving simulator state.
    """
    model, env = run.model, run.train_env
    env.seed(epoch_seed(run.config, epoch))
    model._last_obs = env.reset()
    if isinstance(env, VecNormalize):
        model._last_original_obs = env.get_original_obs()
    model._last_episode_starts = np.ones(env.num_envs, dtype=bool)


def evaluate(run: Run, episodes: int, seed: int) -> dict[str, float]:
    """Deterministic test episodes: any-step success, last-step success, final distance."""
    env, model = run.eval_env, run.model
    env.seed(seed)
    normalizer = run.train_env if isinstance(run.train_env, VecNormalize) else None
    hits, finals, distances = [], [], []
    while len(hits) < episodes:
        obs = env.reset()
        hit = np.zeros(env.num_envs, dtype=bool)
        finished = np.zeros(env.num_envs, dtype=bool)
        while not finished.all():
            policy_obs = normalizer.normalize_obs(obs) if normalizer is not None else obs
            action, _ = model.predict(policy_obs, deterministic=True)
            obs, _, dones, infos = env.step(action)
            hit |= np.array([bool(i.get("is_success", False)) for i in infos]) & ~finished
            for k in np.flatnonzero(dones & ~finished):  # each env's first episode only
                final = infos[k]["terminal_observation"]
                distances.append(float(np.linalg.norm(final["achieved_goal"] - final["desired_goal"])))
                finals.append(bool(infos[k].get("is_success", False)))
                hits.append(bool(hit[k]))
            finished |= dones
    return {
        "test_success_rate": float(np.mean(hits[:episodes])),
        "test_final_success_rate": float(np.mean(finals[:episodes])),
        "test_final_distance": float(np.mean(distances[:episodes])),
    }


def q_mean(run: Run) -> float:
    """Mean Q of a sample batch (a cheap health signal of the critic)."""
    model = run.model
    if model.replay_buffer.size() == 0:
        return float("nan")
    data = model.replay_buffer.sample(256, env=model._vec_normalize_env)
    with th.no_grad():
        if hasattr(model, "q_net"):
            q = model.q_net(data.observations).max(dim=1)[0]
        else:
            q = model.critic(data.observations, model.actor(data.observations))[0]
    return float(q.mean())


def train_epoch(run: Run, epoch: int) -> dict:
    """One epoch of training and testing; returns its metrics row."""
    config, model = run.config, run.model
    algo = ALGOS[config.algo]
    start = time.perf_counter()
    steps_before = model.num_timesteps
    # DDPG's epoch ends with its step budget (ending it from the callback would skip the
    # last cycle's updates); DQN's after a number of episodes, whatever their lengths.
    stats = EpisodeStats(stop_after=config.episodes_per_epoch if algo.discrete else None)
    model.learn(
        total_timesteps=config.episodes_per_epoch * HORIZON,
        callback=stats,
        reset_num_timesteps=False,
        log_interval=None,
        progress_bar=False,
    )
    collect_and_update_s = time.perf_counter() - start
    losses = model.pop_train_stats()
    test = evaluate(run, config.test_episodes, epoch_seed(config, epoch, EVAL_SEED_OFFSET))
    buffer = model.replay_buffer
    dher = isinstance(buffer, DHERReplayBuffer)
    row = {
        "run_id": config.run_id,
        "task": config.task,
        "method": config.method,
        "algo": config.algo,
        "velocity": float(config.velocity),
        "seed": config.seed,
        "epoch": epoch,
        "episodes": (epoch + 1) * config.episodes_per_epoch,
        "env_steps": int(model.num_timesteps),
        "epoch_env_steps": int(model.num_timesteps - steps_before),
        "updates": int(model._n_updates),
        "train_success_rate": stats.successes / max(stats.episodes, 1),
        **test,
        **losses,
        "q_mean": q_mean(run),
        "dher_matches": int(len(buffer.index)) if dher else 0,
        "dher_matches_found": int(buffer.index.total_found) if dher else 0,
        "dher_assembled_fraction": float(buffer.pop_assembled_fraction()) if dher else 0.0,
        "train_s": collect_and_update_s,
        "wall_s": time.perf_counter() - start,
        "n_envs": algo.n_envs,
    }
    return row


def train(config: RunConfig, out: str | Path = "results", on_epoch: Callable[[dict], None] | None = None,
          resume: bool = True) -> list[dict]:
    """Train one run to the end, resuming from its checkpoint if one exists.

    After every epoch: the checkpoint, then metrics.parquet (both atomic; the
    checkpoint holds the rows too, so a kill between the two loses nothing).
    A finished run keeps only its final policy (model.zip, normalizer.pkl).
    """
    config = config.resolved()
    folder = store.run_dir(out, config.run_id)
    store.write_json(folder / "config.json", {"run_id": config.run_id, **config.to_dict()})
    run = build_run(config)
    rows, first = [], 0
    state = checkpoint.load(folder) if resume else None
    if state is not None:
        checkpoint.restore(run, state)
        rows, first = list(state["rows"]), state["epoch"] + 1
        store.write_metrics(folder / "metrics.parquet", rows)
    for epoch in range(first, config.epochs):
        begin_epoch(run, epoch)
        rows.append(train_epoch(run, epoch))
        start = time.perf_counter()
        checkpoint.save(run, epoch, rows, folder)
        rows[-1]["checkpoint_s"] = time.perf_counter() - start
        store.write_metrics(folder / "metrics.parquet", rows)
        if on_epoch is not None:
            on_epoch(rows[-1])
    finish(run, folder)
    return rows


def finish(run: Run, folder: Path) -> None:
    """Keep the trained policy (for videos and evaluation) and drop the bulky checkpoint."""
    store.atomic_write(folder / "model.zip", lambda tmp: run.model.save(tmp))
    if isinstance(run.train_env, VecNormalize):
        store.atomic_write(folder / "normalizer.pkl", lambda tmp: run.train_env.save(tmp))
    (folder / checkpoint.CHECKPOINT).unlink(missing_ok=True)
