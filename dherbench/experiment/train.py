"""One training run: build env and method, then per epoch collect, update, evaluate.

The epoch is the companion code's: ``episodes_per_epoch`` training episodes
(``n_envs`` in parallel; for DDPG 50 cycles of 2 episodes then 40 batches and
one target update), then ``test_episodes`` deterministic episodes. An episode
counts as a success if any of its steps succeeded (companion code); since a
caught goal freezes this is close to last-step success, which is reported too.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from ..baselines.goal_view import InitialGoalTracker, InitialGoalView
from ..baselines.methods import ALGOS, REPLAYS
from ..baselines.normalizer import BaselinesNormalize
from ..checks import check_integer
from ..environments import make_env
from ..seam import sb3
from . import checkpoint, store
from .config import RunConfig, canonical
from .provenance import provenance

EVAL_SEED_OFFSET = 1_000_003  # test episodes never reuse a training seed


class EpisodeStats(BaseCallback):
    """Counts finished training episodes and their any-step success; ends ``learn`` after ``stop_after``.

    It ends it through the model's ``stop_collecting`` (``StopsBetweenRollouts``),
    not by returning False: SB3 asks ``on_step`` before it stores the step, so
    returning False would drop the epoch's last transition, a terminal one, and
    leave an episode buffer's episode open across the next epoch's reset.
    """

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
        if self.stop_after is not None and self.episodes >= self.stop_after:
            self.model.stop_collecting()
        return True


@dataclass
class Run:
    """Everything one run holds while it trains."""

    config: RunConfig
    effective: dict  # what everything below was built from (config.effective())
    model: object
    train_env: VecNormalize | DummyVecEnv
    eval_env: DummyVecEnv


def _vec_env(task: str, parameters: dict, n_envs: int, goal_view: str = "live") -> DummyVecEnv:
    if goal_view == "initial":
        return DummyVecEnv([lambda: InitialGoalView(make_env(task, **parameters))] * n_envs)
    return DummyVecEnv([lambda: make_env(task, **parameters)] * n_envs)


def _normalized(env: DummyVecEnv, normalizer: dict | None):
    """The training env under the run's normaliser: Baselines HER's (``kind`` baselines), VecNormalize's, or none."""
    if normalizer is None:
        return env
    if normalizer.get("kind") == "baselines":
        return BaselinesNormalize(env, **{k: v for k, v in normalizer.items() if k != "kind"})
    return VecNormalize(env, **normalizer)


def goal_view(effective: dict) -> str:
    """The learner's view of the goal (``learner.py``); runs stored before the setting existed saw it live."""
    return effective.get("learner", {}).get("goal_view", "live")


def build_run(config: RunConfig) -> Run:
    """Model, training env and test env, built from the config's effective configuration, seeded."""
    config = config.resolved()
    effective = config.effective()
    task, algo, replay = effective["task"], effective["algorithm"], effective["replay"]
    th.set_num_threads(1)
    set_random_seed(config.seed)

    train_env = _normalized(_vec_env(task["name"], task["parameters"], algo["n_envs"], goal_view(effective)),
                            algo["normalizer"])
    eval_env = _vec_env(task["name"], {**task["parameters"], "reward_type": "sparse"}, algo["n_envs"])

    arguments = copy.deepcopy(algo["arguments"])  # the constructors write into some (policy_kwargs)
    if algo["noise_std"] is not None:
        n_actions = int(np.prod(train_env.action_space.shape))
        arguments["action_noise"] = NormalActionNoise(np.zeros(n_actions), np.full(n_actions, algo["noise_std"]))
    model = ALGOS[algo["name"]].cls(
        algo["policy"],
        train_env,
        replay_buffer_class=REPLAYS[replay["name"]].cls,
        replay_buffer_kwargs=copy.deepcopy(replay["options"]),
        seed=config.seed,
        device="cpu",
        verbose=0,
        **arguments,
    )
    model.set_logger(sb3.silent_logger())  # SB3's default logger leaves a temporary folder per run
    return Run(config, effective, model, train_env, eval_env)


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
    obs = env.reset()
    sb3.start_episodes(model, obs, env.num_envs, env.get_original_obs() if isinstance(env, VecNormalize) else None)


def evaluate(run: Run, episodes: int, seed: int) -> dict[str, float]:
    """Deterministic test episodes: any-step success, last-step success, final distance.

    Success and distance are the task's own, on the real moving goal; with the
    initial-goal view the policy is shown the goal read at reset, as in training.
    """
    env, model = run.eval_env, run.model
    env.seed(seed)
    normalizer = run.train_env if isinstance(run.train_env, VecNormalize) else None
    initial_view = goal_view(run.effective) == "initial"
    hits, finals, distances = [], [], []
    while len(hits) < episodes:
        obs = env.reset()
        tracker = InitialGoalTracker(obs) if initial_view else None
        hit = np.zeros(env.num_envs, dtype=bool)
        finished = np.zeros(env.num_envs, dtype=bool)
        dones = None
        while not finished.all():
            seen = tracker.view(obs, dones) if tracker is not None else obs
            policy_obs = normalizer.normalize_obs(seen) if normalizer is not None else seen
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
    data = model.replay_buffer.sample(256, env=sb3.vec_normalize_env(model))
    with th.no_grad():
        if hasattr(model, "q_net"):
            q = model.q_net(data.observations).max(dim=1)[0]
        else:
            q = model.critic(data.observations, model.actor(data.observations))[0]
    return float(q.mean())


def train_epoch(run: Run, epoch: int) -> dict:
    """One epoch of training and testing; returns its metrics row (columns: ``store.METRICS_SCHEMA``)."""
    config, model = run.config, run.model
    schedule, n_envs = run.effective["schedule"], run.effective["algorithm"]["n_envs"]
    start = time.perf_counter()
    steps_before = model.num_timesteps
    # Episodes of fixed length: the epoch ends with its step budget (ending it from the callback
    # would skip the last cycle's updates). Episodes that end on success (Dy-Snake): after a
    # number of episodes, whatever their lengths, once the last one's final step is stored and
    # trained on (EpisodeStats).
    stats = EpisodeStats(stop_after=config.episodes_per_epoch if run.effective["task"]["terminates_on_success"]
                         else None)
    model.learn(
        total_timesteps=config.episodes_per_epoch * schedule["horizon"],
        callback=stats,
        reset_num_timesteps=False,
        log_interval=None,
        progress_bar=False,
    )
    collect_and_update_s = time.perf_counter() - start
    losses = model.pop_train_stats()
    test = evaluate(run, config.test_episodes, epoch_seed(config, epoch, EVAL_SEED_OFFSET))
    return {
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
        "updates": sb3.n_updates(model),
        "train_success_rate": stats.successes / max(stats.episodes, 1),
        **test,
        **losses,
        "q_mean": q_mean(run),
        **store.METRIC_DEFAULTS,  # every row has every buffer's columns (0 where this buffer reports none)
        **model.replay_buffer.epoch_metrics(),
        "train_s": collect_and_update_s,
        "wall_s": time.perf_counter() - start,
        "n_envs": n_envs,
    }


def train(config: RunConfig, out: str | Path = "results", on_epoch: Callable[[dict], None] | None = None,
          resume: bool = True, stop_after: int | None = None) -> list[dict]:
    """Train one run to the end, resuming from its checkpoint if one exists.

    After every epoch: the checkpoint, then metrics.parquet (both atomic; the
    checkpoint holds the rows too, so a kill between the two loses nothing).
    A finished run keeps only its final policy (model.zip, normalizer.pkl).

    ``stop_after`` N trains only the run's first N epochs: the run is the one
    ``config`` plans (same id, same effective configuration, so whatever reads
    the planned length, DQN's epsilon schedule over ``planned_total_steps``,
    reads all ``config.epochs``), and those epochs are its first N bit for bit.
    Cutting ``epochs`` instead would be another run, on another schedule. The
    run is left as an interrupted one is: resumable (checkpoint kept, no policy).
    """
    config = config.resolved()
    last = config.epochs if stop_after is None else min(config.epochs, check_integer("stop_after", stop_after))
    folder = store.run_dir(out, config.run_id)
    run = build_run(config)
    store.write_json(folder / store.CONFIG, stored_config(config, run.effective))
    rows, first = [], 0
    state = checkpoint.load(folder) if resume else None
    if state is not None:
        checkpoint.restore(run, state)
        rows, first = list(state["rows"]), state["epoch"] + 1
        store.write_metrics(folder / store.METRICS, rows)
    for epoch in range(first, last):
        cpu_start = time.process_time()
        begin_epoch(run, epoch)
        rows.append(train_epoch(run, epoch))
        start = time.perf_counter()
        checkpoint.save(run, epoch, rows, folder)
        rows[-1]["checkpoint_s"] = time.perf_counter() - start
        # CPU time, not wall time, is what a plan can add up: wall time grows with whatever shares the core
        rows[-1]["cpu_s"] = time.process_time() - cpu_start
        store.write_metrics(folder / store.METRICS, rows)
        if on_epoch is not None:
            on_epoch(rows[-1])
    if last == config.epochs:
        finish(run, folder)
    return rows


def finish(run: Run, folder: Path) -> None:
    """Keep the trained policy (for videos and evaluation) and drop the bulky checkpoint."""
    store.atomic_write(folder / store.MODEL, lambda tmp: run.model.save(tmp))
    if isinstance(run.train_env, VecNormalize):
        store.atomic_write(folder / store.NORMALIZER, lambda tmp: run.train_env.save(tmp))
    (folder / store.CHECKPOINT).unlink(missing_ok=True)


def stored_config(config: RunConfig, effective: dict) -> dict:
    """config.json: the request (canonical), the effective configuration its id hashes, and provenance."""
    return {"run_id": config.run_id, **config.to_dict(), "effective": canonical(effective),
            "provenance": {**provenance(), "classes": config.classes()}}
