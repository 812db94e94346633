"""gymnasium-robotics' privates, named once (see ``dherbench.seam``).

The Fetch tasks subclass ``MujocoFetchReachEnv`` / ``MujocoFetchPushEnv`` and
override or call the hooks below; ``check_instance`` verifies, right after
the parent's constructor ran, the attributes the parent sets on ``self``.
"""

from __future__ import annotations

import contextlib
import io

# gymnasium-robotics prints a notice about its Adroit tasks on import; it has
# nothing to do with ours and would precede every command's output.
with contextlib.redirect_stderr(io.StringIO()):
    import gymnasium_robotics
from gymnasium_robotics.envs.fetch.push import MujocoFetchPushEnv
from gymnasium_robotics.envs.fetch.reach import MujocoFetchReachEnv

from . import check, missing_attribute

SUPPORTED = "1.4.x"
INSTALLED = gymnasium_robotics.__version__

# hooks the Fetch tasks override (a renamed hook would silently never run) or call
FETCH_HOOKS = ("_initialize_simulation", "_env_setup", "_reset_sim", "_sample_goal", "_is_success",
               "_step_callback", "_get_obs")
# attributes the parent sets on the instance and the tasks read or replace
FETCH_STATE = ("_utils", "_mujoco", "_model_names", "fullpath", "width", "height", "initial_qpos",
               "initial_gripper_xpos", "model", "data", "goal")
PUSH_STATE = ("height_offset",)

for _parent in (MujocoFetchReachEnv, MujocoFetchPushEnv):
    check("gymnasium-robotics", INSTALLED, SUPPORTED, _parent, FETCH_HOOKS)


def check_instance(env) -> None:
    """One-line ``SeamError`` if a built Fetch env lacks an attribute the tasks rely on."""
    names = FETCH_STATE + (PUSH_STATE if isinstance(env, MujocoFetchPushEnv) else ())
    for name in names:
        if not hasattr(env, name):
            raise missing_attribute("gymnasium-robotics", INSTALLED, SUPPORTED, env, name)


def mujoco_utils(env):
    """The mujoco_utils module (or our cached wrapper of it) the env reads joints through."""
    return env._utils


def set_mujoco_utils(env, utils) -> None:
    env._utils = utils


def mujoco_bindings(env):
    return env._mujoco


def model_names(env):
    return env._model_names


def set_model_names(env, names) -> None:
    env._model_names = names


def env_setup(env, initial_qpos) -> None:
    env._env_setup(initial_qpos=initial_qpos)
