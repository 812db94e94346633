"""Training throughput: our stack against plain torch and stock stable-baselines3, as ratios.

One script, one run; prints markdown tables. "before" is the plain reference
of each optimisation, kept as the test oracles in ``tests/oracles.py`` (stock
SB3 ``HerReplayBuffer`` sampling; DHER / HER+ sampling written plainly; the
DDPG update through SB3's policy calls with torch's Adam); "after" is what runs
by default. Both give bit-identical batches and updates
(``tests/test_exactness.py``); only the time differs.

(a) one DDPG update (3 x 256, batch 256, Dy-Reaching's Dict obs), ours vs the
    same networks' forward + backward + Adam in plain torch on pre-made tensors;
(b) sample cost per batch of 256 for the HER / DHER / HER+ buffers;
(c) one epoch at the companion's schedule (``--cycles`` of the 50 cycles, 2 episodes
    of 50 steps + 40 updates each, then the test episodes) split into collect /
    sample / update / evaluate / checkpoint, for each of the six methods, her
    with the inexact fused-Adam option, stock SB3 DDPG + HerReplayBuffer on the same
    envs, nets, batch and schedule, and the floor (the epoch's updates at the
    plain-torch cost plus its steps on a bare env); ``--rounds`` interleaved
    rounds, each variant's fastest kept;
(d) peak RSS of a run whose 1e6-transition buffer has every page written
    (measured in a child process per buffer, not estimated).

    MUJOCO_GL=egl python benchmarks/bench_training.py [--cycles 10] [--rounds 3] [--skip a,b,d]

All timings use one torch thread. The machine may be shared: ratios are
measured in the same run with interleaved rounds; absolute times are noisy.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import torch as th
import torch.nn.functional as F

TEST_EPISODES = 20


sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # the reference paths (oracles.py)


@contextmanager
def reference_buffers(enabled: bool = True):
    """Make build_run use the plain reference sampling of ``tests/oracles.py`` for every relabelling method."""
    from oracles import REFERENCE_SAMPLING

    from dherbench.baselines import methods

    saved = dict(methods.REPLAYS)
    if enabled:
        for name, cls in REFERENCE_SAMPLING.items():
            methods.REPLAYS[name] = methods.Replay(f"oracles:{cls.__name__}", saved[name].options)
    try:
        yield
    finally:
        methods.REPLAYS.update(saved)


FUSED_ADAM = {"policy_kwargs": {"net_arch": [256, 256, 256], "optimizer_kwargs": {"fused": True}}}


def build(method: str, optimised: bool, cycles: int = 50, test_episodes: int = TEST_EPISODES, hyper: dict = None):
    """A Dy-Reaching run of one epoch of ``cycles`` cycles; ``optimised=False``: the reference paths."""
    from oracles import plain_ddpg_train, use_torch_adam

    from dherbench.experiment.config import RunConfig
    from dherbench.experiment.train import build_run

    config = RunConfig("dy-reaching", method, epochs=1, episodes_per_epoch=2 * cycles, test_episodes=test_episodes,
                       hyperparameters=tuple(sorted((hyper or {}).items())))
    with reference_buffers(enabled=not optimised):
        run = build_run(config)
    if not optimised:  # the plain update with torch's Adam, keeping the losses the train loop reads
        model = run.model
        use_torch_adam(model)
        model.train = lambda gradient_steps, batch_size=100: (plain_ddpg_train(model, gradient_steps, batch_size),
                                                              model.record_losses())
    th.set_num_threads(1)
    return run


def fill(run, episodes: int) -> None:
    """Store real episodes (random actions, through SB3's own collection) without training."""
    model = run.model
    saved = model.learning_starts
    model.learning_starts = 10**9
    from dherbench.experiment.train import begin_epoch

    begin_epoch(run, 0)
    model.learn(total_timesteps=episodes * 50, reset_num_timesteps=False, log_interval=None)
    model.learning_starts = saved


def best(fn, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


# (a) --------------------------------------------------------------------------
def plain_torch_update(obs_dim: int, act_dim: int, batch: int = 256):
    """The same nets, losses and Adam steps as CompanionDDPG on pre-made tensors."""
    def mlp(n_in, n_out, tanh):
        layers = [th.nn.Linear(n_in, 256), th.nn.ReLU(), th.nn.Linear(256, 256), th.nn.ReLU(),
                  th.nn.Linear(256, 256), th.nn.ReLU(), th.nn.Linear(256, n_out)]
        return th.nn.Sequential(*layers, *([th.nn.Tanh()] if tanh else []))

    actor, critic = mlp(obs_dim, act_dim, True), mlp(obs_dim + act_dim, 1, False)
    actor_t, critic_t = mlp(obs_dim, act_dim, True), mlp(obs_dim + act_dim, 1, False)
    opt_a, opt_c = th.optim.Adam(actor.parameters(), 1e-3), th.optim.Adam(critic.parameters(), 1e-3)
    obs, next_obs = th.randn(batch, obs_dim), th.randn(batch, obs_dim)
    actions, rewards, dones = th.rand(batch, act_dim) * 2 - 1, -th.rand(batch, 1).round(), th.zeros(batch, 1)
    actor_params = list(actor.parameters())

    def step():
        with th.no_grad():
            next_q = critic_t(th.cat([next_obs, actor_t(next_obs)], 1))
            target = (rewards + (1 - dones) * 0.98 * next_q).clamp(-50.0, 0.0)
        loss = F.mse_loss(critic(th.cat([obs, actions], 1)), target)
        opt_c.zero_grad()
        loss.backward()
        opt_c.step()
        pi = actor(obs)
        actor_loss = -critic(th.cat([obs, pi], 1)).mean() + pi.pow(2).mean()
        opt_a.zero_grad()
        actor_loss.backward(inputs=actor_params)
        opt_a.step()

    return step


def bench_update(updates: int, rounds: int) -> list[tuple[str, float]]:
    runs = {}
    for optimised in (False, True):
        run = build("her", optimised)
        fill(run, 20)
        runs[optimised] = run
    obs_dim = sum(int(np.prod(s.shape)) for s in runs[True].train_env.observation_space.spaces.values())
    act_dim = int(np.prod(runs[True].train_env.action_space.shape))
    plain = plain_torch_update(obs_dim, act_dim)
    t = {"plain": [], False: [], True: []}
    for _ in range(rounds):  # interleaved
        t["plain"].append(best(lambda: [plain() for _ in range(updates)], 1) / updates)
        for optimised, run in runs.items():
            def update(run=run):
                run.model.train(gradient_steps=updates, batch_size=256)
            t[optimised].append(best(update, 1) / updates)
    plain_s, before_s, after_s = min(t["plain"]), min(t[False]), min(t[True])
    return [
        ("(a) DDPG update, plain torch (ms)", plain_s * 1e3),
        ("(a) DDPG update, ours before (ms)", before_s * 1e3),
        ("(a) DDPG update, ours after (ms)", after_s * 1e3),
        ("(a) update before / plain torch", before_s / plain_s),
        ("(a) update after / plain torch", after_s / plain_s),
    ]


# (b) --------------------------------------------------------------------------
def bench_sample(batches: int, rounds: int) -> list[tuple[str, float]]:
    rows = []
    for method, label in (("her", "HerReplayBuffer"), ("dher", "DHERReplayBuffer"), ("herplus", "HerPlusReplayBuffer")):
        per = {}
        runs = {opt: build(method, opt) for opt in (False, True)}
        for run in runs.values():
            fill(run, 40)
        for optimised, run in runs.items():
            buffer, env = run.model.replay_buffer, run.model._vec_normalize_env
            def sample(buffer=buffer, env=env):
                return [buffer.sample(256, env=env) for _ in range(batches)]
            per[optimised] = best(sample, rounds) / batches
        before = "stock SB3" if method == "her" else "reference"
        rows.append((f"(b) {label} sample, {before} (ms/batch)", per[False] * 1e3))
        rows.append((f"(b) {label} sample, optimised (ms/batch)", per[True] * 1e3))
        rows.append((f"(b) {label} sample after / before", per[True] / per[False]))
    return rows


# (c) --------------------------------------------------------------------------
class PhaseTimer:
    """Wraps the phases of an epoch with timers (time inside model.train, buffer.sample ...)."""

    def __init__(self):
        self.t = {"sample": 0.0, "train": 0.0, "evaluate": 0.0}
        self.wrapped = []

    def unwrap(self) -> None:
        """Put the original attributes back (a wrapped object must pickle again)."""
        for obj, name, original, own in reversed(self.wrapped):
            if own:
                setattr(obj, name, original)
            else:
                delattr(obj, name)
        self.wrapped = []

    def wrap(self, obj, name: str, key: str):
        original = getattr(obj, name)
        own = name in getattr(obj, "__dict__", {})
        self.wrapped.append((obj, name, original, own))

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.t[key] += time.perf_counter() - start

        setattr(obj, name, timed)


def epoch_ours(method: str, optimised: bool, cycles: int, test_episodes: int, hyper: dict = None) -> dict:
    from dherbench.experiment import checkpoint
    from dherbench.experiment import train as train_mod

    run = build(method, optimised, cycles, test_episodes, hyper)
    timer = PhaseTimer()
    timer.wrap(run.model.replay_buffer, "sample", "sample")
    timer.wrap(run.model, "train", "train")
    timer.wrap(train_mod, "evaluate", "evaluate")
    try:
        train_mod.begin_epoch(run, 0)
        start = time.perf_counter()
        row = train_mod.train_epoch(run, 0)
        total = time.perf_counter() - start
    finally:
        timer.unwrap()
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        checkpoint.save(run, 0, [row], Path(tmp))
        ckpt = time.perf_counter() - start
    q_sample = 1  # train_epoch's q_mean draws one batch outside model.train
    sample = timer.t["sample"]
    in_train = timer.t["train"]
    return {
        "collect": row["train_s"] - in_train,
        "sample": sample * (1 - q_sample / max(1, 40 * cycles + q_sample)),
        "update": in_train - sample * (40 * cycles) / (40 * cycles + q_sample),
        "evaluate": timer.t["evaluate"],
        "checkpoint": ckpt,
        "epoch": total + ckpt,
    }


def epoch_stock(cycles: int, test_episodes: int) -> dict:
    """Stock SB3 DDPG + HerReplayBuffer: same nets, batch, schedule and envs; SB3's own save as checkpoint."""
    from stable_baselines3 import DDPG, HerReplayBuffer
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from dherbench.environments import make_env
    from dherbench.experiment.config import RunConfig
    from dherbench.experiment.train import Run, evaluate

    th.set_num_threads(1)
    env = VecNormalize(DummyVecEnv([lambda: make_env("dy-reaching") for _ in range(2)]), norm_obs=True,
                       norm_reward=False, clip_obs=5.0, epsilon=1e-4, gamma=0.98)
    eval_env = DummyVecEnv([lambda: make_env("dy-reaching") for _ in range(2)])
    model = DDPG("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                 replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                 learning_rate=1e-3, buffer_size=1_000_000, batch_size=256, tau=0.05, gamma=0.98,
                 learning_starts=0, train_freq=(50, "step"), gradient_steps=40,
                 action_noise=NormalActionNoise(np.zeros(4), np.full(4, 0.2)),
                 policy_kwargs={"net_arch": [256, 256, 256]}, device="cpu", seed=0, verbose=0)
    th.set_num_threads(1)
    timer = PhaseTimer()
    timer.wrap(model.replay_buffer, "sample", "sample")
    timer.wrap(model, "train", "train")
    start = time.perf_counter()
    model.learn(total_timesteps=cycles * 2 * 50, log_interval=None)
    learn = time.perf_counter() - start
    timer.unwrap()
    start = time.perf_counter()
    stock_config = RunConfig("dy-reaching", "her")
    evaluate(Run(stock_config, stock_config.resolved().effective(), model, env, eval_env), test_episodes, 1)
    evaluate_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        model.save(Path(tmp) / "model.zip")
        model.save_replay_buffer(Path(tmp) / "buffer.pkl")
        env.save(str(Path(tmp) / "vecnormalize.pkl"))
        ckpt = time.perf_counter() - start
    return {
        "collect": learn - timer.t["train"],
        "sample": timer.t["sample"],
        "update": timer.t["train"] - timer.t["sample"],
        "evaluate": evaluate_s,
        "checkpoint": ckpt,
        "epoch": learn + evaluate_s + ckpt,
    }


def epoch_floor(cycles: int, test_episodes: int, rounds: int = 3) -> dict:
    """The epoch's unavoidable compute: its updates at the plain-torch cost plus its env steps on a bare env.

    What an epoch would cost with zero overhead anywhere (no sampling, no
    normalisation, no policy calls, no bookkeeping): the reference point that
    says how far below stock SB3 any implementation of this schedule can go.
    """
    from dherbench.environments import make_env

    updates, steps = 40 * cycles, (2 * cycles + test_episodes) * 50
    step = plain_torch_update(16, 4)  # Dy-Reaching: 10 + 3 + 3 observation features, 4 actions
    update_s = best(lambda: [step() for _ in range(100)], rounds) / 100
    env = make_env("dy-reaching")
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (1000, 4)).astype(np.float32)

    def rollout():
        for i, action in enumerate(actions):
            if i % 50 == 0:
                env.reset()
            env.step(action)

    env_s = best(rollout, rounds) / len(actions)
    return {"collect": (steps - test_episodes * 50) * env_s, "sample": 0.0, "update": updates * update_s,
            "evaluate": test_episodes * 50 * env_s, "checkpoint": 0.0,
            "epoch": updates * update_s + steps * env_s}


EPOCH_VARIANTS = {
    "stock SB3 DDPG+HER": lambda c, t: epoch_stock(c, t),
    "ours her, before": lambda c, t: epoch_ours("her", False, c, t),
    "ours her, after": lambda c, t: epoch_ours("her", True, c, t),
    "ours dher, before": lambda c, t: epoch_ours("dher", False, c, t),
    "ours dher, after": lambda c, t: epoch_ours("dher", True, c, t),
    "ours herplus, after": lambda c, t: epoch_ours("herplus", True, c, t),
    "ours plain (DDPG), after": lambda c, t: epoch_ours("plain", True, c, t),
    "ours dense, after": lambda c, t: epoch_ours("dense", True, c, t),
    "ours dense2, after": lambda c, t: epoch_ours("dense2", True, c, t),
    "ours her, after + fused Adam (inexact option)": lambda c, t: epoch_ours("her", True, c, t, FUSED_ADAM),
    "floor: plain-torch updates + bare env steps": lambda c, t: epoch_floor(c, t),
}


def bench_epochs(cycles: int, test_episodes: int, rounds: int) -> tuple[dict, list[tuple[str, float]]]:
    """Each variant's first epoch from a fresh build, ``rounds`` times, the variants interleaved;
    per variant the fastest round (its phases) is kept."""
    results: dict[str, dict] = {}
    for _ in range(rounds):
        for name, run_epoch in EPOCH_VARIANTS.items():
            phases = run_epoch(cycles, test_episodes)
            if name not in results or phases["epoch"] < results[name]["epoch"]:
                results[name] = phases
    stock = results["stock SB3 DDPG+HER"]["epoch"]
    her_before, her_after = results["ours her, before"]["epoch"], results["ours her, after"]["epoch"]
    ratios = [
        ("(c) her epoch before / stock SB3", results["ours her, before"]["epoch"] / stock),
        ("(c) her epoch after / stock SB3", results["ours her, after"]["epoch"] / stock),
        ("(c) dher epoch before / her before", results["ours dher, before"]["epoch"] / her_before),
        ("(c) dher epoch after / her after", results["ours dher, after"]["epoch"] / her_after),
        ("(c) her epoch after / before", results["ours her, after"]["epoch"] / results["ours her, before"]["epoch"]),
        *[(f"(c) {m} epoch after / her after", results[f"ours {m}, after"]["epoch"] / her_after)
          for m in ("herplus", "plain (DDPG)", "dense", "dense2")],
        ("(c) her epoch after + fused Adam (inexact) / stock SB3",
         results["ours her, after + fused Adam (inexact option)"]["epoch"] / stock),
        ("(c) floor (plain-torch updates + bare env steps) / stock SB3",
         results["floor: plain-torch updates + bare env steps"]["epoch"] / stock),
    ]
    return results, ratios


# (d) --------------------------------------------------------------------------
def _status_mb(field: str) -> float:
    """A field of /proc/self/status in MB (VmHWM: peak resident; RssAnon / RssFile: private heap / mapped files)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def rss_child(kind: str) -> None:
    """Build a run, write every page of its buffer arrays (a buffer full at 1e6), print peak RSS."""
    import dherbench.experiment.train  # noqa: F401  (every import a run makes, before the baseline)

    baseline = _status_mb("VmHWM")
    if kind == "stock-her":
        run = build("her", optimised=False, cycles=1, test_episodes=2)
    elif kind == "her-float32":
        run = build("her", optimised=True, cycles=1, test_episodes=2, hyper={"replay.float32_storage": True})
    else:
        run = build(kind, optimised=True, cycles=1, test_episodes=2)
    buffer = run.model.replay_buffer
    arrays = [buffer.actions, buffer.rewards, buffer.dones, buffer.timeouts, buffer.ep_start, buffer.ep_length,
              *buffer.observations.values(), *buffer.next_observations.values()]
    arrays += [getattr(buffer, name) for name in ("slot_episode",) if hasattr(buffer, name)]
    nbytes = 0
    for array in arrays:
        array[...] = 1  # touch every page
        nbytes += array.nbytes
    if hasattr(buffer, "laws"):
        law = object()
        buffer.laws[...] = law
        nbytes += buffer.laws.nbytes
    print(f"RSS {baseline:.1f} {_status_mb('VmHWM'):.1f} {nbytes / 2**20:.1f} {_status_mb('RssFile'):.1f}")


def bench_rss() -> list[tuple[str, float]]:
    rows = []
    for kind in ("stock-her", "her", "dher", "herplus", "her-float32"):
        out = subprocess.run([sys.executable, __file__, "--rss-child", kind], capture_output=True, text=True,
                             check=True).stdout
        _, base, peak, nbytes, shared = next(line for line in out.splitlines() if line.startswith("RSS")).split()
        label = {"stock-her": "stock SB3 HerReplayBuffer",
                 "her-float32": "ours her, float32_storage=True (inexact option)"}.get(kind, f"ours {kind}")
        rows.append((f"(d) peak RSS, 1e6 buffer, {label} (MB)", float(peak)))
        rows.append(("(d)   of which buffer arrays' nbytes (MB)", float(nbytes)))
        rows.append(("(d)   of which mapped library files, shared between workers (MB)", float(shared)))
    rows.append(("(d)   python + torch + sb3 + dherbench imports alone (MB)", float(base)))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=10, help="cycles per epoch in (c) (paper: 50)")
    parser.add_argument("--test-episodes", type=int, default=4, help="test episodes in (c) (paper: 20)")
    parser.add_argument("--updates", type=int, default=100, help="updates per timing round in (a)")
    parser.add_argument("--batches", type=int, default=100, help="batches per timing round in (b)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--skip", default="", help="comma list of parts to skip: a,b,c,d")
    parser.add_argument("--rss-child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.rss_child:
        rss_child(args.rss_child)
        return
    th.set_num_threads(1)
    skip = set(args.skip.split(","))
    rows: list[tuple[str, float]] = []
    phases = None
    if "a" not in skip:
        rows += bench_update(args.updates, args.rounds)
    if "b" not in skip:
        rows += bench_sample(args.batches, args.rounds)
    if "c" not in skip:
        phases, ratios = bench_epochs(args.cycles, args.test_episodes, args.rounds)
        rows += ratios
    if "d" not in skip:
        rows += bench_rss()
    print("| measurement | value |")
    print("|---|---:|")
    for name, value in rows:
        print(f"| {name} | {value:.3g} |")
    if phases:
        print()
        print(f"Epoch phases (s), {args.cycles} cycles x (2 episodes of 50 steps + 40 updates), "
              f"{args.test_episodes} test episodes; fastest of {args.rounds} interleaved rounds:")
        print()
        keys = ["collect", "sample", "update", "evaluate", "checkpoint", "epoch"]
        print("| run | " + " | ".join(keys) + " |")
        print("|---|" + "---:|" * len(keys))
        for name, phase in phases.items():
            print(f"| {name} | " + " | ".join(f"{phase[k]:.2f}" for k in keys) + " |")


if __name__ == "__main__":
    main()
