"""How hard is each task? Success of scripted policies that know the goal's law, per task setting.

Policies: 'nothing' (zero action), 'chase' (steer to the goal's current
position), 'lead1' (to where it will be one step later). On Dy-Pushing the
gripper steers to a point 3 cm behind the box on the line from the box to that
target and pushes along it (a crude push; the gripper is blocked).
Settings: goal_start (companion / ours) x freeze (recheck / permanent / off);
on Dy-Circling also speed_unit (angle, the default / arc).
Each cell: N seeded episodes (seeds 0..N-1); any-step success (the metric the
train loop reports) and last-step success. Any-step success does not depend on
the freeze (it only acts after a first catch); last-step success does.
Dy-Pushing with goal_start=ours has no fitted path at 0.016 (cell marked '-').

    python benchmarks/scripted_policies.py [--episodes 30] [--tasks dy-reaching,...] [--speed-units angle,arc]
"""
import argparse
import itertools

import numpy as np

import dherbench  # noqa: F401
from dherbench.environments import make_env

TASKS = ["dy-reaching", "dy-circling", "dy-pushing"]
VELOCITIES = [0.001, 0.011, 0.016]
STARTS = ["companion", "ours"]
FREEZES = ["recheck", "permanent", "off"]
POLICIES = {"nothing": None, "chase": 0, "lead1": 1}


def action(env, obs, lead):
    if lead is None:
        return np.zeros(4, dtype=np.float32)
    target = env.goal_law.forward(env.goal, lead) if lead else env.goal
    if env.has_object:  # push: get behind the box, then drive through it towards the target
        box = obs["achieved_goal"]
        push = target - box
        push[2] = 0.0
        unit = push / max(np.linalg.norm(push), 1e-9)
        behind = box - 0.03 * unit
        grip = obs["observation"][:3]
        aim = behind if np.linalg.norm((grip - behind)[:2]) > 0.01 else box + 0.05 * unit
        delta = aim - grip
    else:
        delta = target - obs["achieved_goal"]
    return np.r_[np.clip(delta / 0.05 * 1.5, -1, 1), 0.0].astype(np.float32)


def cell(task, velocity, start, freeze, episodes, speed_unit=None):
    extra = {} if speed_unit is None else {"speed_unit": speed_unit}
    try:
        env = make_env(task, velocity=velocity, goal_start=start, freeze=freeze, **extra).unwrapped
    except ValueError:
        return None
    out = {}
    for name, lead in POLICIES.items():
        hits = finals = 0
        for seed in range(episodes):
            obs, _ = env.reset(seed=seed)
            hit = False
            for _ in range(env.horizon):
                obs, _, _, _, info = env.step(action(env, obs, lead))
                hit |= bool(info["is_success"])
            hits += hit
            finals += bool(info["is_success"])
        out[name] = (hits / episodes, finals / episodes)
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--speed-units", default="angle,arc", help="Dy-Circling's speed units to run")
    args = parser.parse_args()
    print(f"any-step / last-step success, {args.episodes} episodes per cell (seeds 0..{args.episodes - 1})\n")
    print("| task | goal_start | freeze | velocity | " + " | ".join(POLICIES) + " |")
    print("|---|---|---|---|" + "---|" * len(POLICIES))
    for task in args.tasks.split(","):
        units = args.speed_units.split(",") if task == "dy-circling" else [None]
        for unit, start, freeze, v in itertools.product(units, STARTS, FREEZES, VELOCITIES):
            result = cell(task, v, start, freeze, args.episodes, unit)
            values = ["-"] * len(POLICIES) if result is None else [f"{a:.2f} / {f:.2f}" for a, f in result.values()]
            name = task if unit is None else f"{task} ({unit})"
            print(f"| {name} | {start} | {freeze} | {v} | " + " | ".join(values) + " |", flush=True)


if __name__ == "__main__":
    main()
