"""The optimised training paths give bit-for-bit what the reference paths give.

Reference paths: SB3's own ``HerReplayBuffer.sample``; the DHER / HER+ buffers
with ``reference_sampling=True``; ``CompanionDDPG(fast_update=False)``.
"""

import numpy as np
import pytest
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from dherbench.baselines.dher import DHERReplayBuffer
from dherbench.baselines.fast_buffer import FastHerReplayBuffer
from dherbench.baselines.herplus import HerPlusReplayBuffer
from dherbench.environments import make_env
from dherbench.experiment import checkpoint
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import build_run


@pytest.fixture(scope="module")
def venv():
    env = VecNormalize(DummyVecEnv([lambda: make_env("dy-reaching") for _ in range(2)]), norm_obs=True,
                       norm_reward=False, clip_obs=5.0, epsilon=1e-4, gamma=0.98)
    env.seed(3)
    return env


def feed(env, buffers, steps, seed=0, check=None):
    """Random-action episodes from the env, the same transitions into every buffer."""
    rng = np.random.default_rng(seed)
    env.reset()
    original = env.get_original_obs()
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(env.num_envs, 4)).astype(np.float32)
        _, _, dones, infos = env.step(actions)
        next_original = env.get_original_obs()
        stored_next = {k: v.copy() for k, v in next_original.items()}
        for k, done in enumerate(dones):
            if done:
                for key, value in env.unnormalize_obs(infos[k]["terminal_observation"]).items():
                    stored_next[key][k] = value
        for buffer in buffers:
            buffer.add(original, stored_next, actions, env.get_original_reward(), dones, infos)
        if check is not None:
            check()
        original = next_original


def make(cls, env, size=300, **kwargs):
    return cls(size, env.observation_space, env.action_space, env=env, device="cpu", n_envs=env.num_envs, **kwargs)


def assert_same_samples(a, b):
    for name in ("observations", "next_observations"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.keys() == y.keys()
        for k in x:
            assert x[k].dtype == y[k].dtype and th.equal(x[k], y[k]), (name, k)
    for name in ("actions", "rewards", "dones"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape and th.equal(x, y), name


def test_cached_valid_indices_follow_adds_and_overwrites(venv):
    buffer = make(FastHerReplayBuffer, venv, size=170)  # 85 rows per env: episodes of 50 wrap and overwrite
    checks = []

    def check():
        if (buffer.ep_length > 0).any():
            assert np.array_equal(buffer.valid_indices(), np.flatnonzero(buffer.ep_length > 0))
            checks.append(1)

    feed(venv, [buffer], 400, check=check)
    assert buffer.full and len(checks) > 200
    # a checkpoint restore writes ep_length in place: the cache must not survive it
    state = checkpoint.buffer_state(buffer)
    fresh = make(FastHerReplayBuffer, venv, size=170)
    fresh.valid_indices()
    checkpoint.load_buffer_state(fresh, state)
    assert np.array_equal(fresh.valid_indices(), np.flatnonzero(buffer.ep_length > 0))


def test_her_batches_equal_stock_sb3(venv):
    stock, fast = make(HerReplayBuffer, venv), make(FastHerReplayBuffer, venv)
    feed(venv, [stock, fast], 260)  # past the wrap-around of 150 rows per env
    for seed in range(5):
        np.random.seed(seed)
        a = stock.sample(256, env=venv)
        np.random.seed(seed)
        b = fast.sample(256, env=venv)
        assert_same_samples(a, b)
        assert np.random.randint(2**31) == (np.random.seed(seed), stock.sample(256, env=venv),
                                            np.random.randint(2**31))[2]
    np.random.seed(7)
    assert_same_samples(stock.sample(64, env=None), (np.random.seed(7), fast.sample(64, env=None))[1])


@pytest.mark.parametrize("cls", [DHERReplayBuffer, HerPlusReplayBuffer])
def test_relabelling_buffers_equal_their_reference_sampling(venv, cls):
    kwargs = {"distance_threshold": 0.05} if cls is DHERReplayBuffer else {}  # 0.05: matches in few episodes
    buffer = make(cls, venv, size=600, **kwargs)
    feed(venv, [buffer], 500, seed=1)
    if cls is DHERReplayBuffer:
        assert len(buffer.index) > 0
    for seed in range(5):
        batches = []
        for reference in (True, False):
            buffer.reference_sampling = reference
            np.random.seed(seed)
            batches.append(buffer.sample(256, env=venv))
        assert_same_samples(*batches)
    buffer.reference_sampling = False
    # a checkpoint restore into a fresh buffer (derived caches rebuilt) samples the same
    fresh = make(cls, venv, size=600, **kwargs)
    checkpoint.load_buffer_state(fresh, checkpoint.buffer_state(buffer))
    np.random.seed(11)
    expected = buffer.sample(256, env=venv)
    np.random.seed(11)
    assert_same_samples(expected, fresh.sample(256, env=venv))


@pytest.mark.parametrize("method", ["her", "dher"])
def test_fast_update_equals_reference_update(method):
    models = []
    for fast in (True, False):
        config = RunConfig("dy-reaching", method, epochs=1, episodes_per_epoch=4, test_episodes=2,
                           hyperparameters=(("buffer_size", 2000), ("fast_update", fast)))
        run = build_run(config)
        if not fast and hasattr(run.model.replay_buffer, "reference_sampling"):
            run.model.replay_buffer.reference_sampling = True
        run.model.learn(total_timesteps=200, log_interval=None)  # 2 cycles of 40 updates each
        models.append(run.model)
    fast, reference = models
    assert fast._n_updates == reference._n_updates == 80
    for (name, a), (_, b) in zip(fast.policy.state_dict().items(), reference.policy.state_dict().items()):
        assert th.equal(a, b), name
    for opt in ("actor", "critic"):
        sa = getattr(fast, opt).optimizer.state_dict()["state"]
        sb = getattr(reference, opt).optimizer.state_dict()["state"]
        for k in sa:
            for field in ("exp_avg", "exp_avg_sq", "step"):
                assert th.equal(sa[k][field], sb[k][field]), (opt, k, field)
    for key in ("train/critic_loss", "train/actor_loss"):
        assert fast.logger.name_to_value[key] == reference.logger.name_to_value[key]


def test_inexact_float32_storage_is_an_option_off_by_default(venv):
    assert not make(FastHerReplayBuffer, venv).float32_storage
    buffer = make(FastHerReplayBuffer, venv, size=200, float32_storage=True)
    assert all(v.dtype == np.float32 for v in buffer.observations.values())
    feed(venv, [buffer], 60)
    batch = buffer.sample(32, env=venv)
    assert all(th.isfinite(v).all() for v in batch.observations.values())


def test_lean_predict_equals_sb3_predict():
    from stable_baselines3.td3.policies import MultiInputPolicy

    run = build_run(RunConfig("dy-reaching", "her", epochs=1, episodes_per_epoch=2, test_episodes=2,
                              hyperparameters=(("buffer_size", 1000),)))
    policy = run.model.policy
    run.train_env.seed(5)
    obs = run.train_env.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        batch = {k: v + rng.normal(size=v.shape) for k, v in obs.items()}
        assert policy._flat_features(batch) is not None  # the lean path is the one taken
        lean, _ = policy.predict(batch, deterministic=True)
        stock, _ = MultiInputPolicy.predict(policy, batch, deterministic=True)
        assert lean.dtype == stock.dtype and np.array_equal(lean, stock)
    single = {k: v[0] for k, v in obs.items()}  # not a batch: SB3's own path, same result
    assert policy._flat_features(single) is None
    assert np.array_equal(policy.predict(single)[0], MultiInputPolicy.predict(policy, single)[0])


def test_training_process_does_not_import_pandas():
    import subprocess
    import sys

    code = "import sys, dherbench.experiment.runner, dherbench.experiment.train; print('pandas' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
