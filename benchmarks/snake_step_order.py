"""Dy-Snake under both step orders: a scripted policy's catches, and the shortest possible catch.

    python benchmarks/snake_step_order.py [--episodes 2000]

- scripted: each step, move one cell toward the food's *next* cell (the law
  known: ``goal_law.forward(food, 1)``), along the axis with the larger gap
  (ties: x first); catch rate within the horizon and mean steps to the catch.
- shortest: over every action sequence (breadth-first over the snake's
  reachable cells, the task's own clipping and catch rule), the earliest step
  at which a catch is possible, with and without a move that bumps into a wall
  (a clipped move is the only way a 4-action snake can stand still).
Paper grid and actions (30 x 40, 4 actions), food drifting +y one cell a step.
"""

from __future__ import annotations

import argparse

import numpy as np

from dherbench.environments.dy_snake import STEP_ORDERS, DySnakeEnv

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def toward(snake, target) -> int:
    dx, dy = int(target[0] - snake[0]), int(target[1] - snake[1])
    if abs(dx) >= abs(dy) and dx != 0:
        return RIGHT if dx > 0 else LEFT
    if dy != 0:
        return DOWN if dy > 0 else UP
    return UP  # on the food's next cell already: any move (only reached under a wall)


def scripted(order: str, episodes: int) -> tuple[float, float]:
    env = DySnakeEnv(step_order=order)
    times = []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        for t in range(env.horizon):
            target = env.goal_law.forward(obs["desired_goal"], 1)
            obs, _, terminated, truncated, _ = env.step(toward(obs["achieved_goal"], target))
            if terminated:
                times.append(t + 1)
                break
            if truncated:
                break
    return len(times) / episodes, float(np.mean(times)) if times else float("nan")


def _step_cells(cells: np.ndarray, bumps: bool) -> np.ndarray:
    """Cells (a (width, height) bool grid) one 4-action move away, moves clipped at the walls as the task does."""
    out = np.zeros_like(cells)
    out[1:, :] |= cells[:-1, :]  # right
    out[:-1, :] |= cells[1:, :]  # left
    out[:, 1:] |= cells[:, :-1]  # down
    out[:, :-1] |= cells[:, 1:]  # up
    if bumps:  # a move into a wall leaves the snake where it is
        out[0, :] |= cells[0, :]
        out[-1, :] |= cells[-1, :]
        out[:, 0] |= cells[:, 0]
        out[:, -1] |= cells[:, -1]
    return out


def shortest_catch(env: DySnakeEnv, snake, food, order: str, bumps: bool) -> int | None:
    """Earliest step (1-based) at which some action sequence catches the food, None if none within the horizon."""
    cells = np.zeros((env.width, env.height), dtype=bool)
    cells[int(snake[0]), int(snake[1])] = True
    food = np.asarray(food, dtype=np.int64)
    for t in range(1, env.horizon + 1):
        nxt = env.goal_law.forward(food, 1)
        cells = _step_cells(cells, bumps)
        targets = [nxt] if order == "food_first" else [food, nxt]  # snake_first: caught before or after food moves
        if any(cells[int(c[0]), int(c[1])] for c in targets):
            return t
        food = nxt
    return None


def shortest(order: str, episodes: int) -> dict:
    env = DySnakeEnv(step_order=order)
    with_bumps, without = [], []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        with_bumps.append(shortest_catch(env, obs["achieved_goal"], obs["desired_goal"], order, True))
        without.append(shortest_catch(env, obs["achieved_goal"], obs["desired_goal"], order, False))
    solvable = [t for t in with_bumps if t is not None]
    need_wall = [w is not None and n is None for w, n in zip(with_bumps, without)]
    parity = [w is not None and (n is None or n > w) for w, n in zip(with_bumps, without)]
    return {"solvable": len(solvable) / episodes, "mean_shortest": float(np.mean(solvable)),
            "only_with_a_wall": float(np.mean(need_wall)), "faster_with_a_wall": float(np.mean(parity))}


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=2000)
    args = parser.parse_args()
    print(f"{'order':12s} {'scripted catch':>14s} {'mean steps':>10s} {'solvable':>9s} {'shortest':>9s} "
          f"{'only w/ wall':>12s} {'faster w/ wall':>14s}")
    for order in STEP_ORDERS:
        rate, steps = scripted(order, args.episodes)
        s = shortest(order, args.episodes)
        print(f"{order:12s} {rate:14.3f} {steps:10.1f} {s['solvable']:9.3f} {s['mean_shortest']:9.1f} "
              f"{s['only_with_a_wall']:12.3f} {s['faster_with_a_wall']:14.3f}")
