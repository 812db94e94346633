"""A finished run's policy as a small GIF: deterministic episodes rendered offscreen.

The policy network in the run's ``model.zip`` is rebuilt (config.json's "algo"
names the algorithm); for normalised algorithms ``normalizer.pkl`` (a saved VecNormalize)
normalises the observations, with its statistics frozen. The task is built
from the run's own config (velocity, task parameters), rendered as rgb_array
frames (MuJoCo offscreen through EGL unless MUJOCO_GL says otherwise; Dy-Snake
drawn with numpy and scaled up to about ``size`` pixels). Frames are
subsampled until the GIF fits ``max_bytes``.
"""

from __future__ import annotations

import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import check_integer
from ..experiment import store

DEFAULT_NAME = "policy.gif"
FPS = 12  # about real time for Fetch (20 substeps x 2 ms = 0.04 s a step, shown at 1/12 s)
HOLD = 4  # frames the last image of an episode is held, so the outcome can be seen


@dataclass
class RenderResult:
    path: Path
    run_id: str
    episodes: int
    successes: int
    frames: int  # frames in the GIF
    stride: int  # every stride-th rendered frame was kept
    bytes: int


def find_run(results_dir: str | Path, run: str) -> Path:
    """A run folder by run_id or unique prefix; ValueError with a one-line hint otherwise."""
    runs = Path(results_dir) / store.RUNS
    candidates = sorted(p for p in runs.glob(f"{run}*") if p.is_dir()) if run and runs.is_dir() else []
    exact = [p for p in candidates if p.name == run]
    if exact:
        return exact[0]
    if not candidates:
        raise ValueError(f"no run {run!r} under {runs}; list the run ids with "
                         f"`dherbench status --results {results_dir}`")
    if len(candidates) > 1:
        names = ", ".join(p.name for p in candidates[:8]) + (" ..." if len(candidates) > 8 else "")
        raise ValueError(f"run prefix {run!r} matches {len(candidates)} runs ({names}); give more characters")
    return candidates[0]


def _no_policy(folder: Path, config: dict, results_dir) -> str:
    """Why a run has no model.zip, and the command that gets it one."""
    from ..experiment.config import StoredRun
    from ..experiment.recipe import train_command
    from ..experiment.runner import safe_state

    try:
        state = safe_state(StoredRun.from_stored(config, folder.name), results_dir)
        train_command(config, results_dir)
    except Exception as error:  # a config.json we cannot rebuild: say what we can
        return f"run {folder.name} has no model.zip and its config.json cannot be read back ({error})"
    if state.state != "done":
        return (f"run {folder.name} is {state.state} ({state.epochs_done} of {state.epochs} epochs): its policy is "
                f"saved when it finishes; finish it with `{train_command(config, results_dir)}`")
    elsewhere = Path(str(results_dir).rstrip("/") + "-policies")
    return (f"run {folder.name}'s policy is not committed (only its metrics are); train it again with the same id "
            f"(same metrics, and this time the policy is kept): `{train_command(config, elsewhere)}`, then "
            f"`dherbench render {folder.name} --results {elsewhere}`")


def _load_policy(folder: Path, env):
    """The trained policy network of ``model.zip`` and the frozen VecNormalize of ``normalizer.pkl`` (if any).

    Only the policy is rebuilt (SB3's ``load_from_zip_file``, the first step of
    ``ALGOS[algo].cls.load``): the full ``.load`` would also rebuild the
    1e6-transition replay buffer, and SB3's HER buffers refuse to load without
    a training env.
    """
    from stable_baselines3.common.save_util import load_from_zip_file
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from ..baselines.methods import get_algo
    from ..environments import get_task

    config = json.loads((folder / store.CONFIG).read_text())
    get_algo(config.get("algo") or get_task(config.get("task", "")).default_algo)  # a known algorithm
    data, params, _ = load_from_zip_file(folder / store.MODEL, device="cpu", print_system_info=False)
    if not data or "policy" not in (params or {}):
        raise ValueError(f"run {folder.name}: model.zip holds no policy")
    policy = data["policy_class"](data["observation_space"], data["action_space"], lambda _: 0.0,
                                  **data.get("policy_kwargs", {}))
    policy.load_state_dict(params["policy"])
    policy.set_training_mode(False)
    normalizer = None
    if (folder / store.NORMALIZER).exists():
        normalizer = VecNormalize.load(str(folder / store.NORMALIZER), DummyVecEnv([lambda: env]))
        normalizer.training = False
        normalizer.norm_reward = False
    return config, policy, normalizer


def _make_env(config: dict, size: int):
    from ..environments import get_task, make_env

    spec = get_task(config["task"])
    kwargs = dict(config.get("env_kwargs") or {})
    if config.get("velocity") is not None:
        kwargs["velocity"] = config["velocity"]
    os.environ.setdefault("MUJOCO_GL", "egl")  # read when the first MuJoCo renderer is made
    return make_env(spec.name, render_mode="rgb_array", **{**spec.rendering(size), **kwargs})


def _upscale(frame: np.ndarray, size: int) -> np.ndarray:
    k = max(1, size // max(frame.shape[:2]))
    return np.repeat(np.repeat(frame, k, axis=0), k, axis=1) if k > 1 else frame


def _encode(frames: list[np.ndarray], fps: float) -> bytes:
    import imageio.v3 as iio

    buffer = io.BytesIO()
    iio.imwrite(buffer, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
    return buffer.getvalue()


def rollout(policy, env, normalizer, episodes: int, seed: int, size: int) -> tuple[list[list[np.ndarray]], int]:
    """Deterministic episodes: (per episode its frames, reset then every step; episodes that succeeded)."""
    from gymnasium.spaces import Discrete

    discrete = isinstance(env.action_space, Discrete)
    all_frames, successes = [], 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        frames = [_upscale(env.render(), size)]
        done, hit = False, False
        while not done:
            policy_obs = normalizer.normalize_obs(obs) if normalizer is not None else obs
            action, _ = policy.predict(policy_obs, deterministic=True)
            if discrete:
                action = int(np.asarray(action).reshape(-1)[0])
            obs, _, terminated, truncated, info = env.step(action)
            hit |= bool(info.get("is_success", False))
            frames.append(_upscale(env.render(), size))
            done = terminated or truncated
        successes += int(hit)
        all_frames.append(frames)
    return all_frames, successes


def render_run(results_dir: str | Path, run: str, episodes: int = 3, out: str | Path | None = None,
               size: int = 240, max_bytes: int = 600_000, seed: int = 12345) -> RenderResult:
    """Render ``episodes`` deterministic episodes of a finished run's policy into a GIF.

    Default output ``<results>/runs/<run_id>/policy.gif``. Frames are kept every
    stride-th step, the stride doubling until the file is at most ``max_bytes``.
    """
    episodes = check_integer("episodes", episodes)
    folder = find_run(results_dir, run)
    config = json.loads((folder / store.CONFIG).read_text()) if (folder / store.CONFIG).exists() else None
    if config is None:
        raise ValueError(f"run {folder.name} has no config.json")
    if not (folder / store.MODEL).exists():
        raise ValueError(_no_policy(folder, config, results_dir))
    env = _make_env(config, size)
    try:
        config, policy, normalizer = _load_policy(folder, env)
        per_episode, successes = rollout(policy, env, normalizer, episodes, seed, size)
    finally:
        env.close()
    stride = 1
    while True:
        kept = []
        for frames in per_episode:
            chosen = frames[::stride]
            if chosen[-1] is not frames[-1]:
                chosen.append(frames[-1])
            kept += chosen + [frames[-1]] * HOLD
        data = _encode(kept, FPS / stride)
        if len(data) <= max_bytes or len(per_episode[0]) // stride <= 4:
            break
        # the size is about proportional to the frames kept: jump to the stride that should fit
        stride *= 2 ** max(1, math.ceil(math.log2(len(data) / max_bytes)))
    path = Path(out) if out is not None else folder / DEFAULT_NAME
    store.atomic_write(path, lambda tmp: tmp.write_bytes(data))
    return RenderResult(path, folder.name, episodes, successes, len(kept), stride, len(data))


__all__ = ["RenderResult", "find_run", "render_run", "rollout"]
