"""Run-level learner settings: choices that act on the run rather than on one SB3 class (plain data, no torch).

Set as ``--hp NAME=VALUE`` (a grid's ``[hyperparameters]``), recorded in the
effective configuration (so in the run id), for the continuous-control
algorithms (DDPG, TD3, SAC: the ones OpenAI Baselines HER's rollout worker and
normaliser describe; Dy-Snake's DQN has neither, and its configurations are
left as they were).

- ``goal_view``: ``"live"`` (default; the DHER companion code's rollout reads
  the goal after every step) or ``"initial"`` (stock Baselines HER, which the
  paper cites for its DDPG and DDPG+HER: its rollout worker reads the goal once, at
  reset, so the policy's input, the stored transitions, the learning rewards
  and the relabelling all use the goal seen at reset). Test success is always
  measured against the real moving goal.
- ``normalizer``: ``"baselines"`` (default; Baselines HER's, which the
  companion code keeps: ``normalizer.BaselinesNormalize``) or
  ``"vecnormalize"`` (the default in 0.1.0: SB3's VecNormalize over raw steps).

The goal the critic's target gives the next state is an argument of the
algorithm class itself (``CompanionDDPG(next_goal=...)``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Setting:
    choices: tuple[str, ...]
    default: str


SETTINGS: dict[str, Setting] = {
    "goal_view": Setting(("live", "initial"), "live"),
    "normalizer": Setting(("baselines", "vecnormalize"), "baselines"),
}

# Baselines HER's normaliser (normalizer.BaselinesNormalize's arguments, recorded in the effective configuration)
BASELINES_NORMALIZER = {"kind": "baselines", "eps": 0.01, "clip": 5.0, "clip_obs": 200.0}


def applies(algo) -> bool:
    """Whether the learner settings apply to this algorithm spec (those with an observation normaliser)."""
    return algo.normalizer is not None


def split(hyperparameters: dict) -> tuple[dict, dict]:
    """(the other hyperparameters, the learner settings among them)."""
    return ({k: v for k, v in hyperparameters.items() if k not in SETTINGS},
            {k: v for k, v in hyperparameters.items() if k in SETTINGS})


def check(algo, settings: dict) -> None:
    """One-line errors for a learner setting that does not apply or a value that is not a choice."""
    if settings and not applies(algo):
        raise ValueError(f"{', '.join(sorted(settings))} does not apply to algo {algo.name} "
                         f"(no goal-conditioned rollout or normaliser to change)")
    for name, value in settings.items():
        choices = SETTINGS[name].choices
        if value not in choices:
            raise ValueError(f"unknown {name} {value!r}; choose one of {', '.join(choices)}")


def resolve(algo, settings: dict) -> dict:
    """Every learner setting's value for this run (defaults < overrides); {} where they do not apply."""
    if not applies(algo):
        return {}
    return {name: settings.get(name, s.default) for name, s in SETTINGS.items()}


def normalizer_arguments(algo, settings: dict) -> dict | None:
    """The normaliser the run is built with: Baselines HER's, or the algorithm spec's VecNormalize arguments."""
    resolved = resolve(algo, settings)
    if resolved.get("normalizer") == "baselines":
        return dict(BASELINES_NORMALIZER)
    return None if algo.normalizer is None else dict(algo.normalizer)
