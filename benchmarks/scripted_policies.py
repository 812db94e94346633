"""How hard is each task? Success of scripted policies that know the goal's law.

'chase' steers to the goal's current position, 'leadK' to where it will be K
steps later. Run: python benchmarks/scripted_policies.py
"""
import numpy as np, dherbench
from dherbench.environments import make_env
for task in ["dy-reaching", "dy-circling"]:
  for v in [0.001, 0.011, 0.016]:
    env = make_env(task, velocity=v)
    res = {}
    for name, lead in [("chase", 0), ("lead1", 1), ("lead2", 2)]:
        hits = 0
        for s in range(30):
            o, _ = env.reset(seed=s); law = env.unwrapped.goal_law; hit = False
            for t in range(50):
                target = law.forward(o["desired_goal"], lead) if lead else o["desired_goal"]
                a = np.clip((target - o["achieved_goal"]) / 0.05 * 1.5, -1, 1)
                o, r, *_ , info = env.step(np.r_[a, 0].astype(np.float32))
                hit |= bool(info["is_success"])
            hits += hit
        res[name] = hits / 30
    print(task, v, res)
