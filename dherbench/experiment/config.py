"""RunConfig: one training run as a frozen value with a content hash for an id.

Defaults are resolved before hashing, so a run named with and without its
default values is the same run, stored and computed once, in any grid.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace

from ..baselines.methods import check_overrides, default_algo, get_algo, get_method
from ..environments import get_task


@dataclass(frozen=True)
class RunConfig:
    task: str
    method: str
    seed: int = 0
    velocity: float | None = None  # None: the task's default
    algo: str | None = None  # None: DDPG on the robotic tasks, DQN on Dy-Snake
    epochs: int | None = None
    episodes_per_epoch: int | None = None
    test_episodes: int | None = None
    hyperparameters: tuple = field(default_factory=tuple)  # sorted (name, value) overrides
    env_kwargs: tuple = field(default_factory=tuple)  # sorted (name, value) task parameters

    def resolved(self) -> RunConfig:
        """Validated, with every default filled in (what the hash covers)."""
        spec = get_task(self.task)
        method = get_method(self.method)
        algo = get_algo(self.algo or default_algo(spec.discrete))
        if algo.discrete != spec.discrete:
            kind = "discrete" if spec.discrete else "continuous"
            raise ValueError(f"algo {algo.name!r} does not fit {spec.name}'s {kind} actions")
        check_overrides(method, algo, dict(self.hyperparameters))
        velocity = self.velocity
        if velocity is None:
            velocity = spec.parameters()["velocity"]
        _check_velocity(spec, velocity)
        seed = _check_int("seed", self.seed, 0)
        return replace(
            self,
            task=spec.name,
            algo=algo.name,
            velocity=float(velocity) if not spec.discrete else int(velocity),
            seed=seed,
            epochs=_check_int("epochs", self.epochs if self.epochs is not None else algo.epochs, 1),
            episodes_per_epoch=_check_int(
                "episodes_per_epoch", self.episodes_per_epoch or algo.episodes_per_epoch, algo.n_envs),
            test_episodes=_check_int("test_episodes", self.test_episodes or algo.test_episodes, 1),
            hyperparameters=tuple(sorted(dict(self.hyperparameters).items())),
            env_kwargs=tuple(sorted(dict(self.env_kwargs).items())),
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hyperparameters"] = dict(self.hyperparameters)
        d["env_kwargs"] = dict(self.env_kwargs)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        d = dict(d)
        d["hyperparameters"] = tuple(sorted(d.get("hyperparameters", {}).items()))
        d["env_kwargs"] = tuple(sorted(d.get("env_kwargs", {}).items()))
        return cls(**d)

    @property
    def run_id(self) -> str:
        canonical = json.dumps(self.resolved().to_dict(), sort_keys=True, default=str)
        return hashlib.sha256(canonical.encode()).hexdigest()[:12]


def _check_int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_velocity(spec, velocity) -> None:
    if isinstance(velocity, bool) or not isinstance(velocity, (int, float)) or not math.isfinite(velocity) \
            or velocity <= 0:
        raise ValueError(f"velocity must be a finite number > 0, got {velocity!r}")
    if spec.max_velocity is not None and velocity > spec.max_velocity:
        raise ValueError(f"velocity {velocity} is too fast for {spec.name}: valid range (0, {spec.max_velocity:.4f}]")
