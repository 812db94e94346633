"""Why plain DQN's Q on Dy-Snake leaves the returns' bounds: the update's own targets, recorded.

    python benchmarks/snake_q_drift.py VARIANT [--epochs 30] [--seed 0]   # VARIANT: huber, mse, time

Dy-Snake's defaults (paper grid, DQN with gamma 1.0, double Q, the time limit's
done stored as terminal, reward -1 per step): no return is below -50, yet the
committed plain-DQN runs' ``q_mean`` fell to -300 and below. One run of
``--epochs`` x 20 episodes per call, through the train loop's own epochs
(``train.begin_epoch`` / ``train.train_epoch``), with DQN's update replaced by
the same double-Q update that also records, per gradient step, the batch's
terminal fraction, its targets, and the share of samples in the Huber loss's
linear zone. Variants:

- ``huber``: the update as it is (SB3's ``smooth_l1_loss``; OpenAI Baselines'
  deepq, which the companion code trains with, uses a Huber loss too);
- ``mse``: the same with a squared loss;
- ``time``: Huber, with the steps left before the time limit appended to the
  observation, so that the time-limit end is part of the state.

Checks on the stored experience after the run: every episode end is stored as
done (catches and time limits), its next observation is the episode's last one
(one move from the observation, not a reset), the target network changes every
``target_update_interval`` steps and only then, and the observation's scale.
Prints one line per epoch and a summary. Measured results: benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import copy

import gymnasium as gym
import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3.common.vec_env import DummyVecEnv

from dherbench.baselines.methods import ALGOS, REPLAYS
from dherbench.environments import make_env
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import Run, begin_epoch, build_run, train_epoch
from dherbench.seam import sb3

VARIANTS = ("huber", "mse", "time")


class StepsLeft(gym.Wrapper):
    """Appends the steps left before the time limit to the observation (the time-limit end made observable)."""

    def __init__(self, env):
        super().__init__(env)
        space = env.observation_space["observation"]
        low, high = np.append(space.low, 0).astype(np.float32), np.append(space.high, env.unwrapped.horizon)
        self.observation_space = gym.spaces.Dict({**env.observation_space.spaces,
                                                  "observation": gym.spaces.Box(low, high.astype(np.float32))})
        self._left = 0

    def _with_time(self, obs):
        return {**obs, "observation": np.append(obs["observation"], self._left).astype(np.float32)}

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._left = self.env.unwrapped.horizon
        return self._with_time(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._left -= 1
        return self._with_time(obs), reward, terminated, truncated, info


def build(config: RunConfig, variant: str) -> Run:
    """The run the train loop builds; with ``time``, the same algorithm on envs that show the steps left."""
    run = build_run(config)
    if variant != "time":
        return run
    effective = run.effective
    task, algo, replay = effective["task"], effective["algorithm"], effective["replay"]

    def venv(parameters):
        return DummyVecEnv([lambda: StepsLeft(make_env(task["name"], **parameters))])

    train_env = venv(task["parameters"])
    eval_env = venv({**task["parameters"], "reward_type": "sparse"})
    model = ALGOS[algo["name"]].cls(algo["policy"], train_env, replay_buffer_class=REPLAYS[replay["name"]].cls,
                                    replay_buffer_kwargs=copy.deepcopy(replay["options"]), seed=config.seed,
                                    device="cpu", verbose=0, **copy.deepcopy(algo["arguments"]))
    model.set_logger(sb3.silent_logger())
    return Run(config, effective, model, train_env, eval_env)


class Recorder:
    """DQN's double-Q update (``CompanionDQN.train``) with a choice of loss, recording what it computes."""

    def __init__(self, model, loss: str):
        self.model, self.loss = model, loss
        self.rows: list[dict] = []
        self.target_changes: list[int] = []  # num_timesteps at which the target net's weights changed
        self._target_sum = self._target_digest()

    def _target_digest(self) -> float:
        return float(sum(p.double().sum() for p in self.model.q_net_target.parameters()))

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        model = self.model
        digest = self._target_digest()
        if digest != self._target_sum:
            self.target_changes.append(model.num_timesteps)
            self._target_sum = digest
        model.policy.set_training_mode(True)
        sb3.update_learning_rate(model, model.policy.optimizer)
        for _ in range(gradient_steps):
            data = model.replay_buffer.sample(batch_size, env=sb3.vec_normalize_env(model))
            with th.no_grad():
                next_actions = model.q_net(data.next_observations).argmax(dim=1, keepdim=True)
                next_q = th.gather(model.q_net_target(data.next_observations), dim=1, index=next_actions)
                target_q = data.rewards + (1 - data.dones) * model.gamma * next_q
            current_q = th.gather(model.q_net(data.observations), dim=1, index=data.actions.long())
            if self.loss == "mse":
                loss = F.mse_loss(current_q, target_q)
            else:
                loss = F.smooth_l1_loss(current_q, target_q)
            model.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(model.policy.parameters(), model.max_grad_norm)
            model.policy.optimizer.step()
            sb3.count_update(model)
            residual = (target_q - current_q).detach()
            done = data.dones.bool()
            self.rows.append({
                "loss": loss.item(), "q": current_q.mean().item(), "target": target_q.mean().item(),
                "target_min": target_q.min().item(), "done": done.float().mean().item(),
                "linear": (residual.abs() > 1).float().mean().item(),
                # the terminal samples' pull: their residuals' mean (each clipped at 1 by Huber)
                "done_residual": residual[done].mean().item() if done.any() else float("nan"),
            })
        model.logger.record("train/loss", float(np.mean([r["loss"] for r in self.rows[-gradient_steps:]])))


def check_stored(run: Run, episodes: int) -> dict:
    """What the buffer holds at episode ends, and the observation's scale."""
    buffer = run.model.replay_buffer
    n = buffer.size()
    obs, next_obs = buffer.observations["observation"][:n, 0], buffer.next_observations["observation"][:n, 0]
    done = buffer.dones[:n, 0].astype(bool)
    achieved = buffer.next_observations["achieved_goal"][:n, 0]
    desired = buffer.next_observations["desired_goal"][:n, 0]
    caught = done & (np.abs(achieved - desired).sum(axis=1) == 0)
    move = np.abs(next_obs[:, :2] - obs[:, :2]).sum(axis=1)  # the snake's own move: 0 (clipped) or 1
    return {
        "stored": n, "dones": int(done.sum()), "episodes": episodes, "caught": int(caught.sum()),
        "timeouts": int((done & ~caught).sum()),
        "episode_end_next_is_one_move": bool((move[done] <= 1).all()),
        "obs_abs_max": float(np.abs(obs).max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("variant", choices=VARIANTS)
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    config = RunConfig("dy-snake", "plain", seed=args.seed, epochs=args.epochs).resolved()
    run = build(config, args.variant)
    recorder = Recorder(run.model, "mse" if args.variant == "mse" else "huber")
    run.model.train = recorder.train  # the learn loop calls self.train
    interval = run.model.target_update_interval
    print(f"variant {args.variant}, seed {args.seed}, {args.epochs} epochs x {config.episodes_per_epoch} episodes, "
          f"target update every {interval} steps")
    print("epoch steps test_success q_mean batch_q target_min done_frac linear_frac done_residual")
    start = 0
    for epoch in range(args.epochs):
        begin_epoch(run, epoch)
        row = train_epoch(run, epoch)
        rows, start = recorder.rows[start:], len(recorder.rows)
        mean = {k: float(np.nanmean([r[k] for r in rows])) if rows else float("nan") for k in
                ("q", "target_min", "done", "linear", "done_residual")}
        print(f"{epoch} {row['env_steps']} {row['test_success_rate']:.2f} {row['q_mean']:.1f} {mean['q']:.1f} "
              f"{mean['target_min']:.1f} {mean['done']:.3f} {mean['linear']:.3f} {mean['done_residual']:.1f}",
              flush=True)
    stored = check_stored(run, args.epochs * config.episodes_per_epoch)
    gaps = np.diff(recorder.target_changes)
    updates = len(recorder.target_changes)
    q = [r["q"] for r in recorder.rows]
    per_update = (q[-1] - q[len(q) // 2]) / max(1, (len(q) - len(q) // 2) / interval)
    print("stored:", stored)
    print(f"target net changed {updates} times, every {sorted(set(gaps.tolist()))} steps; "
          f"batch Q changed {per_update:+.2f} per target update over the second half; "
          f"last batch Q {np.mean(q[-interval:]):.1f}")


if __name__ == "__main__":
    main()
