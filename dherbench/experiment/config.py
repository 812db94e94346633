"""RunConfig: one training run as a frozen value, and its effective configuration, whose hash is its id.

A RunConfig is what was asked for (task, method, velocity, seed, schedule and
overrides). ``resolved()`` validates it, fills in the defaults, puts each
override in its default's form (``in_form_of``: ``gamma=1`` is 1.0; by name,
``HYPERPARAMETER_FORMS``: ``train_freq=50`` is ``(50, "step")``) and drops
the overrides that only restate a default. ``effective()`` is everything the run's
objects are built with: every argument the algorithm class receives (its
defaults merged with the spec's and the overrides), every replay-buffer option,
every task parameter (constructor defaults included), the schedule and the
seed. ``train.build_run`` builds the run from exactly that dictionary, and the
run id is a hash of it, so naming a default explicitly gives the same id and
changing a default in code gives a new one (a setting added at the default
that computes what the code computed before is hashed only off that default,
``HASHED_OFF_DEFAULT_ONLY``, so adding it keeps stored ids). Classes are named by their
registry entries (a class moved to another module computes the same);
``classes()`` gives their Python names for the provenance.

The task's ``protocol`` (``TaskSpec.protocol``) numbers what the train loop
does with its configurations (epoch layout, evaluation seeds, the success rule,
where an epoch ends); it is hashed too, and bumped, for the tasks it concerns
only, by any change that makes the same configuration compute something else.
It is per task so that a fix that changes only one task's runs leaves every
other task's run ids, and their stored runs, as they are.
"""

from __future__ import annotations

import enum
import hashlib
import inspect
import json
import math
import numbers
from dataclasses import asdict, dataclass, field, replace

from ..checks import check_integer, is_number
from ..environments import get_task
from ..environments.base import HORIZON

SCHEDULE_KEYS = ("epochs", "episodes_per_epoch", "test_episodes")
RUN_LEVEL_TASK_PARAMETERS = {"velocity": "--velocity", "reward_type": "the method"}  # not settable by --env


@dataclass(frozen=True)
class RunConfig:
    task: str
    method: str
    seed: int = 0
    velocity: float | None = None  # None: the task's default
    algo: str | None = None  # None: the task's default algorithm (DDPG; DQN on Dy-Snake)
    epochs: int | None = None
    episodes_per_epoch: int | None = None
    test_episodes: int | None = None
    hyperparameters: tuple = field(default_factory=tuple)  # sorted (name, value) overrides
    env_kwargs: tuple = field(default_factory=tuple)  # sorted (name, value) task parameters

    def resolved(self) -> RunConfig:
        """Validated, every default filled in, overrides in their defaults' form, those that restate one dropped."""
        from ..baselines.methods import check_overrides, get_algo, get_method

        spec = get_task(self.task)
        method = get_method(self.method)
        algo = get_algo(self.algo or spec.default_algo)
        if algo.discrete != get_algo(spec.default_algo).discrete:
            kind = "discrete" if algo.discrete else "continuous"
            raise ValueError(f"algo {algo.name!r} needs {kind} actions, which {spec.name} does not have; "
                             f"use {spec.default_algo}")
        hyperparameters = dict(self.hyperparameters)
        check_overrides(method, algo, hyperparameters)
        env_kwargs = spec.expand(dict(self.env_kwargs))  # geometry="companion" -> width, height, n_actions
        for name, where in RUN_LEVEL_TASK_PARAMETERS.items():
            if name in env_kwargs:
                raise ValueError(f"task parameter {name} is set by {where}, not by --env")
        parameters = spec.parameters()
        unknown = sorted(set(env_kwargs) - set(parameters))
        if unknown:
            valid = [p for p in parameters if p not in RUN_LEVEL_TASK_PARAMETERS] + sorted(spec.named_settings)
            raise ValueError(f"unknown task parameter {', '.join(unknown)} for {spec.name}; choose from "
                             f"{', '.join(valid)}")
        velocity = parameters["velocity"] if self.velocity is None else self.velocity
        velocity = _check_velocity(spec, velocity, env_kwargs)
        n_envs = algo.n_envs
        episodes = check_integer("episodes_per_epoch", _default(self.episodes_per_epoch, algo.episodes_per_epoch))
        if episodes % n_envs:
            raise ValueError(f"episodes_per_epoch must be a multiple of {n_envs} for {algo.name} ({n_envs} episodes "
                             f"run in parallel), got {episodes}")
        resolved = replace(
            self,
            task=spec.name,
            algo=algo.name,
            velocity=velocity,
            seed=check_integer("seed", self.seed, 0),
            epochs=check_integer("epochs", _default(self.epochs, algo.epochs)),
            episodes_per_epoch=episodes,
            test_episodes=check_integer("test_episodes", _default(self.test_episodes, algo.test_episodes)),
            hyperparameters=(),
            env_kwargs=(),
        )
        base = resolved.effective()  # with no overrides: what each override is compared with
        hyperparameters = {k: _in_default_form(k, v, _current(base, k)) for k, v in hyperparameters.items()}
        kept_hyper = {k: v for k, v in hyperparameters.items() if not _restates(base, k, v)}
        kept_env = stored_env_kwargs(spec.name, env_kwargs)
        return replace(resolved, hyperparameters=tuple(sorted(kept_hyper.items())),
                       env_kwargs=tuple(sorted(kept_env.items())))

    def effective(self) -> dict:
        """Everything this (resolved) run is built with, as Python values; ``canonical`` of it is hashed."""
        from ..baselines import learner
        from ..baselines.methods import ALGOS, METHODS, algorithm_arguments, replay_options, split_replay

        spec = get_task(self.task)
        method, algo = METHODS[self.method], ALGOS[self.algo]
        hyper, learner_overrides = learner.split(dict(self.hyperparameters))
        algo_overrides, replay_overrides = split_replay(hyper)
        parameters = dict(spec.parameters())
        parameters.update(dict(self.env_kwargs), velocity=self.velocity, reward_type=method.reward_type)
        horizon = parameters.get("horizon", HORIZON)
        arguments = algorithm_arguments(algo, algo_overrides)
        if "planned_total_steps" in arguments and "planned_total_steps" not in algo_overrides:
            arguments["planned_total_steps"] = self.epochs * self.episodes_per_epoch * horizon
        if algo.cycle_per_episode and "train_freq" not in algo_overrides:
            arguments["train_freq"] = (horizon, "step")
        facts = {"distance_threshold": parameters["distance_threshold"],
                 "terminal_on_success": bool(spec.env_class.terminates_on_success), "seed": self.seed}
        effective = {
            "protocol": spec.protocol,
            "seed": self.seed,
            "task": {"name": spec.name, "parameters": parameters,
                     "terminates_on_success": facts["terminal_on_success"]},
            "algorithm": {"name": algo.name, "policy": "MultiInputPolicy",
                          "arguments": arguments, "n_envs": algo.n_envs,
                          "normalizer": learner.normalizer_arguments(algo, learner_overrides),
                          "noise_std": algo.noise_std},
            "replay": {"name": method.replay, "options": replay_options(method, facts, replay_overrides,
                                                                            spec.replay_defaults)},
            "schedule": {"epochs": self.epochs, "episodes_per_epoch": self.episodes_per_epoch,
                         "test_episodes": self.test_episodes, "horizon": horizon},
        }
        settings = learner.resolve(algo, learner_overrides)
        if settings:  # the continuous-control algorithms only (learner.py); DQN's configuration is as before
            effective["learner"] = settings
        return effective

    @classmethod
    def reproducing(cls, saved: dict) -> RunConfig:
        """The request that computes a stored run's effective configuration again under today's code.

        ``saved`` is a config.json's contents. Every stored value that differs from
        today's default becomes an override; the result is checked to hash to the
        stored id. ``ValueError`` (naming the settings) where today's code cannot
        express the stored configuration, e.g. a setting it no longer has.
        """
        from ..baselines.methods import REPLAY_PREFIX

        names = {f for f in cls.__dataclass_fields__} - {"hyperparameters", "env_kwargs"}
        base = cls.from_dict({k: v for k, v in saved.items() if k in names}).resolved()
        today = canonical(base.effective())
        effective = with_added_defaults(saved["effective"], today)  # same id: config_hash drops them again
        sections = (("algorithm", "arguments", ""), ("replay", "options", REPLAY_PREFIX), ("task", "parameters", None))
        hyper, env, unknown = {}, {}, []
        for section, key, prefix in sections:
            stored, current = effective[section][key], today[section][key]
            unknown += [f"{section}.{k}" for k in set(stored) ^ set(current)]
            for k, v in stored.items():
                if k in current and v != current[k] and not (section == "task" and k in RUN_LEVEL_TASK_PARAMETERS):
                    (env if prefix is None else hyper)[k if prefix is None else prefix + k] = v
        stored, current = effective.get("learner", {}), today.get("learner", {})  # run-level learner settings
        unknown += [f"learner.{k}" for k in set(stored) ^ set(current)]
        hyper.update({k: v for k, v in stored.items() if k in current and v != current[k]})
        if unknown:
            raise ValueError(f"today's code cannot express {', '.join(sorted(unknown))} of run {saved.get('run_id')}")
        request = replace(base, hyperparameters=tuple(sorted(hyper.items())), env_kwargs=tuple(sorted(env.items())))
        if request.run_id != config_hash(effective):
            raise ValueError(f"today's code computes run {saved.get('run_id')} differently (its id would be "
                             f"{request.run_id})")
        return request.resolved()

    def classes(self) -> dict:
        """Python names of the classes this run is built from (recorded with the provenance, not hashed)."""
        from ..baselines.methods import ALGOS, METHODS, REPLAYS

        return {"task": qualified_name(get_task(self.task).env_class),
                "algorithm": qualified_name(ALGOS[self.algo].cls),
                "replay": qualified_name(REPLAYS[METHODS[self.method].replay].cls)}

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hyperparameters"] = dict(self.hyperparameters)
        d["env_kwargs"] = dict(self.env_kwargs)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        """A RunConfig from ``to_dict`` (or a stored config.json: extra keys are ignored)."""
        names = {f for f in cls.__dataclass_fields__}
        d = {k: v for k, v in d.items() if k in names}
        d["hyperparameters"] = tuple(sorted(_mapping(d.get("hyperparameters", {}), "hyperparameters").items()))
        d["env_kwargs"] = tuple(sorted(_mapping(d.get("env_kwargs", {}), "env_kwargs").items()))
        return cls(**d)

    @property
    def run_id(self) -> str:
        return config_hash(self.resolved().effective())


@dataclass(frozen=True)
class StoredRun:
    """A run as its folder's config.json describes it, read without resolving anything.

    Listing stored runs (``dherbench status``) takes the id from the file
    rather than recomputing it, so it needs neither torch nor the run's classes.
    """

    run_id: str
    task: str
    method: str
    seed: int
    velocity: float
    algo: str
    epochs: int
    episodes_per_epoch: int
    test_episodes: int
    # the overrides its request kept (those that differ from a default), as RunConfig holds them: what tells
    # two runs of one task, method, velocity and seed apart (``status`` names them)
    hyperparameters: tuple = ()
    env_kwargs: tuple = ()

    def __post_init__(self):
        for name in ("hyperparameters", "env_kwargs"):  # a dict or JSON's [[name, value], ...] as sorted pairs
            value = getattr(self, name)
            pairs = value.items() if isinstance(value, dict) else (tuple(p) for p in value)
            object.__setattr__(self, name, tuple(sorted(pairs)))

    @classmethod
    def from_stored(cls, saved: dict, folder_name: str) -> StoredRun:
        """From a config.json's contents; ``ValueError`` naming what is missing or mistyped."""
        types = {"task": str, "method": str, "seed": int, "velocity": numbers.Real, "algo": str, "epochs": int,
                 "episodes_per_epoch": int, "test_episodes": int}
        bad = [k for k, t in types.items() if isinstance(saved.get(k), bool) or not isinstance(saved.get(k), t)]
        bad += [k for k in ("hyperparameters", "env_kwargs") if not isinstance(saved.get(k, {}), dict)]
        if bad:
            raise ValueError(f"config.json lacks or mistypes {', '.join(bad)}")
        return cls(run_id=str(saved.get("run_id", folder_name)), **{k: saved[k] for k in types},
                   hyperparameters=saved.get("hyperparameters", {}), env_kwargs=saved.get("env_kwargs", {}))


# Settings added with a default that computes exactly what the code computed before they existed
# (a test of the change holds each equivalence): hashed only where a run departs from that default,
# so adding one keeps every stored run's id; the effective configuration records them either way.
# (section, key, setting, the default): e.g. DQN's td_loss (after 0.3.0), "huber" as before.
HASHED_OFF_DEFAULT_ONLY = (
    ("algorithm", "arguments", "td_loss", "huber"),
    ("algorithm", "arguments", "flush_subnormals", False),  # after 0.4.0; off: the optimiser steps of before
    ("replay", "options", "search", "exact"),  # DHER's match search (after 0.4.0); exact: the only one before
)


def hashed_form(effective: dict) -> dict:
    """``canonical(effective)`` less the settings of ``HASHED_OFF_DEFAULT_ONLY`` that are at their default:
    what a run's id hashes, and what tells two stored configurations apart."""
    out = canonical(effective)
    for section, key, name, default in HASHED_OFF_DEFAULT_ONLY:
        block = out.get(section, {}).get(key)
        if isinstance(block, dict) and name in block and block[name] == canonical(default):
            del block[name]
    return out


def with_added_defaults(stored: dict, today: dict) -> dict:
    """A stored effective configuration (a copy) with each ``HASHED_OFF_DEFAULT_ONLY`` setting it predates
    filled in at its default, where today's configuration ``today`` has the setting."""
    out = canonical(stored)
    for section, key, name, default in HASHED_OFF_DEFAULT_ONLY:
        block, current = out.get(section, {}).get(key), today.get(section, {}).get(key, {})
        if isinstance(block, dict) and name in current and name not in block:
            block[name] = canonical(default)
    return out


def config_hash(effective: dict) -> str:
    text = json.dumps(hashed_form(effective), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def stored_env_kwargs(task: str, env_kwargs: dict) -> dict:
    """Task parameters as a resolved run's request (and so its config.json) holds them: named settings expanded
    (geometry="companion": width, height, n_actions), values that restate the task's default dropped. Analysis
    reads a grid's settings through it to find the runs they made."""
    spec = get_task(task)
    parameters = spec.parameters()
    stored = {}
    for k, v in spec.expand(dict(env_kwargs)).items():
        v = spec.parameter_forms[k](v) if k in spec.parameter_forms else in_form_of(v, parameters.get(k, _MISSING))
        if k not in parameters or canonical(v) != canonical(parameters[k]):
            stored[k] = v
    return stored


def in_form_of(value, reference):
    """``value`` in the type of the default ``reference`` where both are numbers (or equal-length sequences of
    them): an integral float where the default is an int (``width=20.0``: 20), a float where it is a float
    (``gamma=1``: 1.0). Two spellings of one computation then give one run id; any other value is left as
    given, for the env or the algorithm to check (``batch_size=256.5`` stays 256.5)."""
    if is_number(value) and is_number(reference):
        if not isinstance(reference, numbers.Integral):
            return float(value)
        return int(value) if math.isfinite(value) and value == int(value) else value
    if isinstance(value, (list, tuple)) and isinstance(reference, (list, tuple)) and len(value) == len(reference):
        return tuple(in_form_of(v, r) for v, r in zip(value, reference))
    return value


def _in_default_form(name: str, value, default):
    """The override ``name=value`` spelled as its default is: by name first (``HYPERPARAMETER_FORMS``), then
    by type (``in_form_of``)."""
    form = HYPERPARAMETER_FORMS.get(name)
    return in_form_of(form(value, default) if form else value, default)


def train_freq_form(value, default):
    """SB3 reads a bare ``train_freq=n`` as ``(n, "step")``: either spelling in the default's form, so that
    ``train_freq=50`` and DDPG's ``(50, "step")`` (or ``(1, "step")`` and DQN's ``1``) are one run id."""
    if isinstance(default, (list, tuple)) and is_number(value):
        return (value, "step")
    if is_number(default) and isinstance(value, (list, tuple)) and len(value) == 2 and value[1] == "step":
        return value[0]
    return value


# Hyperparameters that may be spelled otherwise than their default and still mean it, by name.
HYPERPARAMETER_FORMS = {"train_freq": train_freq_form}


def canonical(value):
    """``value`` as plain JSON data, the same for equal configurations in any process.

    Tuples become lists, classes and functions their qualified names, numpy
    scalars and arrays plain numbers and lists. Anything else is refused, so
    no object's memory address can slip into an id.
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, enum.Enum):
        return canonical(value.value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        value = float(value)
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # numpy arrays and scalars
        return canonical(value.tolist())
    if inspect.isclass(value) or inspect.isfunction(value) or inspect.isbuiltin(value):
        return qualified_name(value)
    raise TypeError(f"cannot put a {type(value).__name__} into a run's configuration: {value!r}")


def qualified_name(obj) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def _restates(base: dict, name: str, value) -> bool:
    """Whether the override ``name=value`` leaves the effective configuration ``base`` as it is."""
    current = _current(base, name)
    return current is not _MISSING and canonical(current) == canonical(value)


def _current(base: dict, name: str):
    """The value the effective configuration ``base`` gives the override ``name`` (``_MISSING``: none)."""
    from ..baselines.methods import replay_option

    if name in base.get("learner", {}):
        return base["learner"][name]
    if replay_option(name) is not None:
        return base["replay"]["options"].get(replay_option(name), _MISSING)
    return base["algorithm"]["arguments"].get(name, _MISSING)


_MISSING = object()


def _default(value, default):
    """``value`` unless it was not given (None); 0 stays 0 (and is then refused by the range check)."""
    return default if value is None else value


def _mapping(value, name: str) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a table of NAME = VALUE, got {value!r}")
    return value


def _check_velocity(spec, velocity, env_kwargs=None):
    """A finite positive number within the task's range; a whole number of cells per step on a grid task."""
    if not is_number(velocity) or not math.isfinite(velocity) or velocity <= 0:
        raise ValueError(f"velocity must be a finite number > 0, got {velocity!r}")
    if isinstance(spec.parameters()["velocity"], numbers.Integral):
        if velocity != int(velocity):
            raise ValueError(f"velocity on {spec.name} is whole cells per step, an integer >= 1, got {velocity!r}")
        return int(velocity)
    limit = spec.velocity_limit(env_kwargs)
    if limit is not None and velocity > limit:
        raise ValueError(f"velocity {velocity} is too fast for {spec.name}: valid range (0, {limit:.4f}]")
    return float(velocity)
