"""Stored runs written as train() leaves them, and checks on drawn images: what the analysis tests share.

Nothing is trained: a run is its config.json and one metrics row per epoch of a given curve, so a test can
state the answer it expects from the report, the claims or a figure.
"""

import imageio.v3 as iio
import numpy as np

from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import stored_config

EPOCHS = 50  # the Fetch grids' schedule (fig3, goalview, velocity): a figure reads only its grid's schedule


def write_run(root, task, method, seed, curve, velocity=None, epochs=EPOCHS, episodes_per_epoch=None,
              test_episodes=None, hyperparameters=(), env_kwargs=(), q_mean=-1.0, final_curve=None):
    """A stored run as train() leaves it: config.json and one metrics row per epoch of ``curve`` (any-step test
    success; ``final_curve``: last-step success, default the same)."""
    config = RunConfig(task, method, seed=seed, velocity=velocity, epochs=epochs,
                       episodes_per_epoch=episodes_per_epoch, test_episodes=test_episodes,
                       hyperparameters=tuple(sorted(dict(hyperparameters).items())),
                       env_kwargs=tuple(sorted(dict(env_kwargs).items()))).resolved()
    folder = store.run_dir(root, config.run_id)
    store.write_json(folder / store.CONFIG, stored_config(config.resolved(), config.resolved().effective()))
    rows = [{
        "run_id": config.run_id, "task": config.task, "method": method, "algo": config.algo,
        "velocity": float(config.velocity), "seed": seed, "epoch": e, "episodes": (e + 1) * config.episodes_per_epoch,
        "env_steps": (e + 1) * config.episodes_per_epoch * 50, "updates": e, "train_success_rate": float(s),
        "test_success_rate": float(s), "test_final_success_rate": float(s if final_curve is None else final_curve[e]),
        "test_final_distance": 0.1,
        "critic_loss": 0.0, "actor_loss": 0.0, "q_mean": float(q_mean), "dher_matches": 0, "dher_matches_found": 0,
        "dher_assembled_fraction": 0.0, "train_s": 1.0, "wall_s": 1.0, "n_envs": 2, "checkpoint_s": 0.0,
    } for e, s in enumerate(curve)]
    store.write_metrics(folder / store.METRICS, rows)
    return config.run_id


def rising(top, speed, seed, n=EPOCHS, noise=0.03):
    """A learning curve that rises towards ``top``; ``speed`` = epochs to get most of the way."""
    rng = np.random.default_rng(seed)
    x = np.arange(1, n + 1)
    return np.clip(top * (1 - np.exp(-x / speed)) + rng.normal(0, noise, n), 0, 1)



def variance(path):
    image = iio.imread(path).astype(float)
    return float(image[..., :3].std())


def has_colour(path, hex_colour, tolerance=12):
    image = iio.imread(path)[..., :3].astype(int)
    rgb = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    return bool((np.abs(image - rgb).max(axis=-1) <= tolerance).sum() > 50)
