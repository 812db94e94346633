"""The optimised training paths give bit-for-bit what the reference paths give.

Reference paths (``oracles.py``): SB3's own ``HerReplayBuffer.sample``; DHER's
and HER+'s sampling written plainly; the DDPG update written through SB3's
policy calls with torch's Adam.
"""

import numpy as np
import pytest
import torch as th
from oracles import REFERENCE_SAMPLING, plain_ddpg_train, use_torch_adam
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
    oracle_cls = REFERENCE_SAMPLING["dher" if cls is DHERReplayBuffer else "herplus"]
    buffer, oracle = make(cls, venv, size=600, **kwargs), make(oracle_cls, venv, size=600, **kwargs)
    feed(venv, [buffer, oracle], 500, seed=1)
    if cls is DHERReplayBuffer:
        assert len(buffer.index) > 0 and np.array_equal(buffer.index.matches, oracle.index.matches)
    for seed in range(5):
        np.random.seed(seed)
        expected = oracle.sample(256, env=venv)
        np.random.seed(seed)
        assert_same_samples(expected, buffer.sample(256, env=venv))
    # a checkpoint restore into a fresh buffer (derived caches rebuilt) samples the same
    fresh = make(cls, venv, size=600, **kwargs)
    checkpoint.load_buffer_state(fresh, checkpoint.buffer_state(buffer))
    np.random.seed(11)
    expected = buffer.sample(256, env=venv)
    np.random.seed(11)
    assert_same_samples(expected, fresh.sample(256, env=venv))


@pytest.mark.parametrize("method", ["her", "dher"])
def test_fast_update_equals_reference_update(method, monkeypatch):
    models = []
    for fast in (True, False):
        config = RunConfig("dy-reaching", method, epochs=1, episodes_per_epoch=4, test_episodes=2,
                           hyperparameters=(("buffer_size", 2000),))
        if not fast:  # the oracle: plain sampling, the plain update, torch's Adam
            from dherbench.baselines import methods

            replay = methods.REPLAYS[method]
            oracle = f"oracles:{REFERENCE_SAMPLING[method].__name__}"
            monkeypatch.setitem(methods.REPLAYS, method, methods.Replay(oracle, replay.options))
        run = build_run(config)
        if not fast:
            use_torch_adam(run.model)
            run.model.train = lambda gradient_steps, batch_size=100, m=run.model: plain_ddpg_train(
                m, gradient_steps, batch_size)
        run.model.learn(total_timesteps=200, log_interval=None)  # 2 cycles of 40 updates each
        models.append(run.model)
    fast, reference = models
    from dherbench.baselines.flat_adam import FlatAdam

    assert isinstance(fast.actor.optimizer, FlatAdam) and isinstance(fast.critic.optimizer, FlatAdam)
    assert type(reference.actor.optimizer) is th.optim.Adam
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


def _mlp(seed):
    th.manual_seed(seed)
    return th.nn.Sequential(th.nn.Linear(16, 256), th.nn.ReLU(), th.nn.Linear(256, 256), th.nn.ReLU(),
                            th.nn.Linear(256, 4), th.nn.Tanh())


def _adam_steps(net, opt, steps, seed, lr=None):
    gen = th.Generator().manual_seed(seed)
    for i in range(steps):
        if lr is not None and i == steps // 2:
            opt.param_groups[0]["lr"] = lr  # SB3 sets the learning rate like this before each train call
        x = th.randn(64, 16, generator=gen) * 10.0 ** float(th.randint(-3, 3, (1,), generator=gen))
        opt.zero_grad()
        net(x).pow(2).mean().backward()
        opt.step()


def test_flat_adam_equals_torch_adam():
    from dherbench.baselines.flat_adam import FlatAdam

    ours, theirs = _mlp(0), _mlp(0)
    flat, stock = FlatAdam(ours.parameters(), lr=1e-3), th.optim.Adam(theirs.parameters(), lr=1e-3)
    _adam_steps(ours, flat, 200, seed=1, lr=3e-4)
    _adam_steps(theirs, stock, 200, seed=1, lr=3e-4)
    for a, b in zip(ours.parameters(), theirs.parameters()):
        assert th.equal(a, b)
        assert th.equal(flat.state[a]["exp_avg"], stock.state[b]["exp_avg"])
        assert th.equal(flat.state[a]["exp_avg_sq"], stock.state[b]["exp_avg_sq"])
        assert float(flat.state[a]["step"]) == float(stock.state[b]["step"]) == 200


def test_flat_adam_state_moves_both_ways_with_torch_adam():
    from dherbench.baselines.flat_adam import FlatAdam

    nets = [_mlp(0) for _ in range(3)]
    first = th.optim.Adam(nets[0].parameters(), lr=1e-3)
    _adam_steps(nets[0], first, 30, seed=2)
    # torch Adam -> FlatAdam: continue in a fresh net and optimiser
    nets[1].load_state_dict(nets[0].state_dict())
    flat = FlatAdam(nets[1].parameters(), lr=1e-3)
    flat.load_state_dict(first.state_dict())
    # FlatAdam -> torch Adam, through a pickle as a checkpoint does
    import pickle

    from dherbench.experiment.checkpoint import _own_storage

    _adam_steps(nets[1], flat, 10, seed=3)
    _adam_steps(nets[0], first, 10, seed=3)
    nets[2].load_state_dict(pickle.loads(pickle.dumps(_own_storage(nets[1].state_dict()))))
    stock = th.optim.Adam(nets[2].parameters(), lr=1e-3)
    stock.load_state_dict(pickle.loads(pickle.dumps(_own_storage(flat.state_dict()))))
    for net, opt in ((nets[0], first), (nets[1], flat), (nets[2], stock)):
        for p in net.parameters():
            p.grad = None  # FlatAdam relinks a dropped gradient
        _adam_steps(net, opt, 10, seed=4)
    for a, b, c in zip(*(n.parameters() for n in nets)):
        assert th.equal(a, b) and th.equal(a, c)


def test_flat_adam_equals_torch_adam_with_zero_and_subnormal_second_moments():
    """``FlatAdam.floor_sqrt`` (raising moments below 2**-126 before the root) leaves every bit as torch's Adam
    computes it: a late run's state, dead units' moments decaying through the subnormal range and zeros."""
    from dherbench.baselines.flat_adam import FlatAdam

    tiny = th.finfo(th.float32).tiny
    ours, theirs = _mlp(0), _mlp(0)
    flat, stock = FlatAdam(ours.parameters(), lr=1e-3), th.optim.Adam(theirs.parameters(), lr=1e-3)
    _adam_steps(ours, flat, 3, seed=5)
    _adam_steps(theirs, stock, 3, seed=5)
    dead = slice(0, 6000)
    flat._exp_avg_sq[dead] = th.cat([th.logspace(-34, -45, 4000), th.zeros(2000)])  # normal .. subnormal, zeros
    flat._exp_avg[dead] = th.logspace(-20, -40, 6000)
    import pickle

    from dherbench.experiment.checkpoint import _own_storage

    stock.load_state_dict(pickle.loads(pickle.dumps(_own_storage(flat.state_dict()))))  # a copy: no shared moments
    assert (flat._exp_avg_sq < tiny).sum() > 3000
    floored = []
    original = FlatAdam._floor_is_exact
    FlatAdam._floor_is_exact = lambda self, c2, eps: floored.append(original(self, c2, eps)) or floored[-1]
    try:
        gen = th.Generator().manual_seed(6)
        for step in range(100):
            x = th.randn(64, 16, generator=gen)
            for net, opt in ((ours, flat), (theirs, stock)):
                opt.zero_grad()
                net(x).pow(2).mean().backward()
                offset = 0
                for p in net.parameters():  # the dead block keeps a zero gradient (at step 50, a tiny one)
                    low, high = max(0, dead.start - offset), min(p.numel(), dead.stop - offset)
                    if low < high:
                        p.grad.view(-1)[low:high] = 1e-21 if step == 50 else 0.0
                    offset += p.numel()
                opt.step()
            for a, b in zip(ours.parameters(), theirs.parameters()):
                assert th.equal(a, b), step
    finally:
        FlatAdam._floor_is_exact = original
    assert floored and all(floored)  # the floor was taken at every step
    for a, b in zip(ours.parameters(), theirs.parameters()):
        assert th.equal(flat.state[a]["exp_avg_sq"], stock.state[b]["exp_avg_sq"])
        assert th.equal(flat.state[a]["exp_avg"], stock.state[b]["exp_avg"])
    assert (flat._exp_avg_sq < tiny).sum() > 1000  # the moments themselves are left as they are


def test_the_sqrt_floor_is_skipped_where_it_would_not_be_exact():
    from dherbench.baselines.flat_adam import FlatAdam

    flat = FlatAdam(_mlp(0).parameters(), lr=1e-3)
    assert flat._floor_is_exact(0.0316, 1e-8)
    assert not flat._floor_is_exact(0.0316, 1e-30)  # eps this small: its ulp is below sqrt(tiny) / c2
    assert not flat._floor_is_exact(1e-5, 1e-8)
