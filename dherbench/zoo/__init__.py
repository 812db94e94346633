"""DHER and HER+ in rl-baselines3-zoo: hyperparameter files for ``--conf-file``.

``pip install 'dherbench[zoo]'``, then::

    python -m rl_zoo3.train --algo ddpg --env dherbench/DyReaching-v0 --gym-packages dherbench \\
        --conf-file dherbench.zoo

The zoo reads one entry per environment id from a file of one algorithm, so
there is one module per method and algorithm family (``CONFS``):

- ``dherbench.zoo``: DHER; DDPG or TD3 on the Fetch tasks, DQN on Dy-Snake;
- ``dherbench.zoo.herplus``: HER+, the same algorithms;
- ``dherbench.zoo.sac``, ``dherbench.zoo.sac_herplus``: DHER, HER+ with SAC on the Fetch tasks.

Each entry is built from the configuration ``dherbench train`` resolves for
that task, method and algorithm (``RunConfig.effective()``), so nothing is
written twice: the companion code's hyperparameters (the train cycle of one episode per
env, then 40 batches of 256, for DDPG and TD3 the Gaussian noise 0.2),
``n_envs``, ``n_timesteps`` (the whole schedule: epochs x episodes x horizon),
and ``replay_buffer_class`` / ``replay_buffer_kwargs`` (the method's options
and the task's facts, as ``dherbench.sb3_replay`` gives them). Every entry
also logs ``is_success`` to the zoo's monitor files (``plot_train -y success``)
and checks at the start of training that ``--algo`` is one its module serves
(``AlgorithmCheck``).

A zoo run is not a run of dherbench's protocol. It trains SB3's own classes
with the zoo's loop, so it does not reproduce:

- Baselines HER's observation normaliser (updated once per stored episode
  batch from relabelled transitions): the zoo normalises with SB3's
  ``VecNormalize`` over raw steps, as ``--hp normalizer=vecnormalize`` does;
- the companion code's DDPG (``CompanionDDPG``): random_eps exploration, the
  action L2 penalty, the target clipped to [-1/(1-gamma), 0] and one target
  update per cycle instead of one per batch (``next_goal``: SB3's DDPG
  evaluates s_{t+1} with g_{t+1}, as the default ``next`` does);
- the companion code's DQN (``CompanionDQN``): double Q-learning; the
  exploration schedule spans ``n_timesteps``, which is what
  ``planned_total_steps`` gives, but the zoo counts steps where a Dy-Snake
  epoch counts episodes (20 per epoch, ending early on a catch); the TD loss
  (``td_loss``: SB3's DQN has the Huber loss, as the default ``huber`` does;
  ``td_loss=squared`` has no zoo entry);
- the epochs: each epoch's envs reseeded, then test episodes whose success is
  any step's (the companion code's count); the zoo's ``EvalCallback`` (``--eval-freq``,
  ``--eval-episodes``) counts the last step's ``is_success`` instead;
- the initial-goal view (``--hp goal_view=initial``): entries run the live
  goal, dherbench's default;
- ``flush_subnormals`` (off by default, an option of every dherbench algorithm
  class): SB3's classes have no such argument, so entries run without it, as
  dherbench's default does;
- seeds: the zoo's ``--seed`` seeds SB3 and the envs its own way, and the
  buffer's own generator (DHER's match index) takes its default, so no zoo run
  repeats a stored run's numbers.

``hyperparameters(method, algo)`` builds a file's entries for any of
``dherbench.METHOD_NAMES``, for your own ``--conf-file my_conf.py``.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator, Mapping
from functools import cached_property

from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback

from ..baselines import learner
from ..baselines.methods import REPLAYS, get_algo, get_method, init_defaults
from ..environments import TASKS
from ..experiment.config import RunConfig, canonical

__all__ = ["CONFS", "AlgorithmCheck", "Entries", "hyperparameters", "hyperparams"]

# module -> (method, the algorithms its entries are built for and serve); the first one
# that fits a task builds its entry (DDPG and TD3 share every setting the zoo takes)
CONFS: dict[str, tuple[str, tuple[str, ...]]] = {
    "dherbench.zoo": ("dher", ("ddpg", "td3", "dqn")),
    "dherbench.zoo.herplus": ("herplus", ("ddpg", "td3", "dqn")),
    "dherbench.zoo.sac": ("dher", ("sac",)),
    "dherbench.zoo.sac_herplus": ("herplus", ("sac",)),
}

MONITOR = {"info_keywords": ("is_success",)}  # the zoo's monitor.csv gets an is_success column


def stock_class(algo: str) -> type:
    """The stable-baselines3 class under an algorithm of ours (``--algo`` in the zoo builds that one)."""
    return next(c for c in get_algo(algo).cls.__mro__ if c.__module__.startswith("stable_baselines3."))


def not_expressed(algo: str) -> list[str]:
    """Arguments of our algorithm class that SB3's own does not take, so no zoo entry carries them."""
    return sorted(set(init_defaults(get_algo(algo).cls)) - set(init_defaults(stock_class(algo))))


def _fits(task, algo: str) -> bool:
    return get_algo(task.default_algo).discrete == get_algo(algo).discrete


def entry(task: str, method: str, algo: str) -> dict:
    """One zoo entry: what ``dherbench train`` resolves for this run, in the keys the zoo takes."""
    spec = get_algo(algo)
    # the zoo's normaliser is VecNormalize: take the configuration that uses it
    settings = (("normalizer", "vecnormalize"),) if learner.applies(spec) else ()
    config = RunConfig(task, get_method(method).name, algo=spec.name, hyperparameters=settings).resolved()
    effective = config.effective()
    algorithm, schedule = effective["algorithm"], effective["schedule"]
    stock = init_defaults(stock_class(spec.name))
    arguments = {k: v for k, v in algorithm["arguments"].items()  # the spec's choices and what differs from SB3's
                 if k in stock and (k in spec.hyperparameters or canonical(v) != canonical(stock[k]))}
    out = {"policy": algorithm["policy"], "n_envs": algorithm["n_envs"],
           "n_timesteps": schedule["epochs"] * schedule["episodes_per_epoch"] * schedule["horizon"], **arguments}
    if algorithm["noise_std"] is not None:
        out.update(noise_type="normal", noise_std=algorithm["noise_std"])
    if algorithm["normalizer"] is not None:
        out["normalize"] = dict(algorithm["normalizer"])
    defaults = TASKS[config.task].parameters()
    env_kwargs = {k: v for k, v in effective["task"]["parameters"].items() if canonical(v) != canonical(defaults[k])}
    if env_kwargs:
        out["env_kwargs"] = env_kwargs
    out["replay_buffer_class"] = class_expression(REPLAYS[effective["replay"]["name"]].cls)
    out["replay_buffer_kwargs"] = {**effective["replay"]["options"], "seed": None}  # as sb3_replay(seed=None)
    out["monitor_kwargs"] = copy.deepcopy(MONITOR)
    return out


def class_expression(cls: type) -> str:
    """How the zoo names a replay buffer: an expression it evaluates (in ``rl_zoo3.exp_manager``).

    A string, not the class, because the zoo's ``enjoy`` tests the saved name for
    ``"HerReplayBuffer"`` to know that loading the model needs the env; the
    comment says so where the class name does not.
    """
    import dherbench

    public = f"dherbench.{cls.__name__}" if getattr(dherbench, cls.__name__, None) is cls \
        else f"{cls.__module__}.{cls.__name__}"
    expression = f"get_class_by_name({public!r})"
    if issubclass(cls, HerReplayBuffer) and "HerReplayBuffer" not in public:
        expression += "  # a HerReplayBuffer: enjoy passes it the env"
    return expression


def hyperparameters(method: str, algo: str) -> dict[str, dict]:
    """Zoo entries by Gymnasium id for ``method`` trained with ``algo``, on every task ``algo`` can run."""
    return {task.env_id: entry(task.name, method, algo) for task in TASKS.values() if _fits(task, algo)}


class Entries(Mapping):
    """A conf module's ``hyperparams``: each lookup a fresh copy (the zoo deletes keys from the entry it reads)."""

    def __init__(self, module: str):
        if module not in CONFS:
            raise ValueError(f"unknown zoo conf {module!r}; choose one of {', '.join(CONFS)}")
        self.module = module

    @cached_property
    def _entries(self) -> dict[str, dict]:  # built on first use: importing a conf module builds nothing
        method, algos = CONFS[self.module]
        entries = {}
        for task in TASKS.values():
            served = [a for a in algos if _fits(task, a)]
            if served:
                check = {f"{__name__}.AlgorithmCheck": {"algos": served, "conf": self.module}}
                entries[task.env_id] = {**entry(task.name, method, served[0]), "callback": [check]}
        return entries

    def __getitem__(self, env_id: str) -> dict:
        return copy.deepcopy(self._entries[env_id])

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)


class AlgorithmCheck(BaseCallback):
    """Stops a zoo run whose ``--algo`` is not one its conf module was built for, naming the module that is.

    The zoo picks an entry by environment id alone, so without this a SAC run
    would quietly train with DDPG's action noise.
    """

    def __init__(self, algos: list[str], conf: str):
        super().__init__()
        self.algos, self.conf = list(algos), conf

    def _init_callback(self) -> None:
        if any(type(self.model) is stock_class(a) for a in self.algos):
            return
        name = type(self.model).__name__
        method = CONFS[self.conf][0]
        others = [m for m, (meth, algos) in CONFS.items() if meth == method and name.lower() in algos]
        hint = f"; for --algo {name.lower()} use --conf-file {others[0]}" if others else ""
        raise ValueError(f"{self.conf} holds settings for --algo {' or '.join(self.algos)}, not {name}{hint}")

    def _on_step(self) -> bool:
        return True


hyperparams = Entries(__name__)
"""What ``--conf-file dherbench.zoo`` reads: DHER entries (see the module docstring)."""
