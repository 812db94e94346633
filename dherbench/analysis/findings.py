"""Findings a figure's section states beside its data, measured by the benchmarks named in them.

They are not computed from the stored runs: their numbers change only when those benchmarks are measured again.
A new finding is an entry here, under its figure's id.
"""

FIGURE_FINDINGS: dict[str, tuple[str, ...]] = {
    "3b": (
        "**Why Dy-Circling is easy here.** The companion code advances the goal's angle by v radians per step "
        "(`speed_unit=angle`, the default: the paper gives only v = 0.011), which on the 0.1 m circle is 1.1 mm per "
        "step, a ninth of the 10 mm tolerance. A policy that only follows where the goal is stays within the "
        "tolerance, so the task is close to reaching a still goal, and seeing the goal late costs little. On "
        "Dy-Reaching the goal moves 11 mm per step, more than the tolerance, and a follower always lags outside "
        "it. Read as a speed, the paper's v = 0.011 is `--env speed_unit=arc` (11 mm of arc per step): the arc "
        "grid runs it, and \"Why Figure 3b may have moved its goal faster: the speed unit\" tests it.",
    ),
    "6": (
        "**How plain DQN's Q was found to drift** (the mechanism is in \"Why Dy-Snake's DQN fails\" above). "
        "`benchmarks/snake_q_drift.py` recorded the update's own targets: they are computed as intended (terminal "
        "flags at catches and time limits, next observations at episode ends, the double-Q target, target updates "
        "every 500 steps), and under the Huber loss Q falls by 1 - 2p per target update (p, the batch's terminal "
        "fraction, is about 0.02; measured: -0.96). A squared loss let Q settle near -1/p (-47 after 60 epochs), "
        "and the steps left in the observation stop it at -25. Measurements: `benchmarks/README.md`, \"Why plain "
        "DQN's Q on Dy-Snake leaves the returns' bounds\".",
        "**The epoch-end fix (protocol 2).** Before 0.3.0 every Dy-Snake epoch dropped its last step, a terminal "
        "one, from the replay buffer (the train loop stopped from a callback that stable-baselines3 asks before "
        "storing the step). Runs made before the fix were moved out of the reference results "
        "(`benchmarks/results/snake-full-budget-dropped-epoch-end/`): what this section draws was made since.",
        "**The geometry does not decide the ordering.** DQN, DQN+HER and DHER on the paper's 30 x 40 grid with "
        "four actions and on the companion code's 20 x 20 grid with five (`--env geometry=companion`), 2 seeds, "
        "1,000 episodes each, final success (last 10% of epochs) of seeds 0 / 1 on the paper's grid and on the "
        "companion's: DQN 0.06 / 0.06 and 0.08 / 0.06 (a random "
        "policy catches 0.056 and 0.157), DQN+HER 0.62 / 0.72 and 0.98 / 1.00, DHER 0.78 / 0.64 and 1.00 / 1.00. "
        "On either grid plain DQN's Q falls below -50 and it stays at a random policy's level; the smaller grid "
        "makes HER and DHER easier. Neither gives the paper's \"DQN better than DQN+HER\". Runs and table: "
        "`benchmarks/results/snake-geometry-1000-episodes/` (`benchmarks/snake_geometry.py`).",
        "**With a squared TD loss the geometry decides whether DQN learns.** The same 1,000 episodes, DQN with "
        "`td_loss=squared`, seeds 0 / 1: on the companion's 20 x 20 grid final success 0.74 / 1.00 (Q settles at "
        "-34 / -19), on the paper's 30 x 40 grid 0.18 / 0.06 (Q bounded at -40 / -45, the policy near a random "
        "one's). The paper's \"DQN approaches DHER around 800 episodes\" fits a squared-loss DQN on the companion "
        "code's grid, not on the grid its text describes, which is the one this figure's grids run. Runs: the same "
        "folder (`benchmarks/snake_geometry.py run --methods plain --losses squared`).",
    ),
}
