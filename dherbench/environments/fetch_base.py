"""What the three Fetch tasks share: the moving goal on a gymnasium-robotics Fetch arm.

Dy-Reaching, Dy-Circling and Dy-Pushing (one file each beside this one) subclass
gymnasium-robotics' MuJoCo Fetch reach and push environments and change only
what the paper changes: the goal moves by a law every step, the tolerance is
1 cm, and the reward is one of the paper's three.

Step order follows the companion code: unless the freeze holds it, the goal
moves by its law, then the parent applies the action, steps the physics and
observes, so observation and reward see the new goal (the paper's
r(s_t, a_t, g_{t+1})). The freeze (``freeze``): the paper's goals "change at
every timestep" (section 3.1) whatever the agent does (section 4.1), which is
``"off"``; the companion's Fetch tasks hold a caught goal, which is the default:

- ``"recheck"`` (companion code, default): at the start of every step, the goal
  stays put if the achieved goal is within eps of it, and moves on again once
  the gripper (or object) has left;
- ``"permanent"`` (the default in 0.1.0): a caught goal stays where it
  was caught for the rest of the episode;
- ``"off"``: the goal always moves.

Where the goal starts (``goal_start``; the paper says only "randomly chosen"):

- ``"companion"`` (default): the companion code's start distribution, axis
  and goal height; the path may leave the reachable region, and such a goal can
  no longer be caught (that is the companion's task);
- ``"ours"``: the path is fitted inside a region the gripper (or, for pushing,
  the object on the table) can reach for the whole horizon; a velocity whose
  path cannot fit raises a ValueError naming the largest one that does.

The regions were measured on gymnasium-robotics 1.4.2 / MuJoCo 3.11 by driving
the gripper to grid points (tests/test_fetch_tasks.py keeps that measurement
honest). Every private of gymnasium-robotics used here is reached through
``dherbench.seam.robotics``.
"""

from __future__ import annotations

import inspect

import numpy as np
from gymnasium.utils.ezpickle import EzPickle

from ..checks import check_integer
from ..seam import robotics
from .base import HORIZON, GoalFreeObservation
from .laws import LineLaw
from .rewards import check_positive, check_reward_type, goal_distance, is_success, reward_from_distance

# Boxes (low, high) that every goal position must stay in, measured (see module docstring).
# Reach: the gripper gets within eps of this box's corners at the goal height.
# Below x ~0.95 m it hits its own body; at the y extremes it reaches x ~1.5 m only.
REACH_REGION = (np.array([1.05, 0.25, 0.40]), np.array([1.50, 1.25, 0.90]))
# Push: the table top (x 1.05..1.55, y 0.40..1.10) less the object's half size (2.5 cm).
TABLE_REGION = (np.array([1.075, 0.425, 0.0]), np.array([1.525, 1.075, 1.0]))

FREEZES = ("recheck", "permanent", "off")  # see the module docstring
GOAL_STARTS = ("companion", "ours")
COMPANION_GOAL_Z = 0.5  # the companion code's goal height on the reach tasks (the gripper starts at ~0.535)


def check_choice(name: str, value, choices) -> str:
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of {', '.join(choices)}")
    return value


def check_direction(direction) -> tuple[float, float, float]:
    d = np.asarray(direction, dtype=np.float64)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or not np.any(d):
        raise ValueError(f"direction must be a finite non-zero 3-vector, got {direction!r}")
    return tuple(float(x) for x in d)


def fit_line_start(rng, anchor, jitter, direction, travel, region) -> np.ndarray:
    """Start of a straight path of length ``travel`` whose every point lies in ``region``.

    ``goal_start="ours"``: the jitter window round the anchor (the gripper) is
    clipped, per axis, to the starts whose whole path fits; where it lies
    entirely beyond them it slides back along the direction of motion to the
    nearest place where the path fits, keeping its width where the feasible
    range is that wide (else taking all of it), so the goal then starts behind
    the anchor and passes it. A window that only overlaps the feasible starts is
    cut, not slid. Dy-Reaching's 20 cm y window: [0.649, 0.70] at 0.011 (cut to
    5 cm), [0.25, 0.45] at 0.016 (slid); Dy-Pushing's 30 cm window at 0.011:
    [0.425, 0.525] (slid, cut to the 10 cm that fit).
    """
    d = np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
    lo = region[0] - np.minimum(0.0, d * travel)  # feasible starts, per axis
    hi = region[1] - np.maximum(0.0, d * travel)
    if np.any(lo > hi + 1e-12):
        raise ValueError("goal path does not fit the workspace")
    width = 2 * np.asarray(jitter, dtype=np.float64)
    w_lo = np.clip(anchor - jitter, lo, hi)
    w_hi = np.clip(anchor + jitter, lo, hi)
    too_far = anchor - jitter > hi  # window entirely beyond the feasible starts
    w_lo = np.where(too_far, np.maximum(lo, hi - width), w_lo)
    too_near = anchor + jitter < lo
    w_hi = np.where(too_near, np.minimum(hi, lo + width), w_hi)
    return rng.uniform(w_lo, np.maximum(w_lo, w_hi))


def max_line_velocity(direction, region, horizon=HORIZON) -> float:
    """Largest speed whose path of ``horizon`` steps still fits ``region`` (no jitter)."""
    d = np.abs(np.asarray(direction) / np.linalg.norm(direction))
    moving = d > 0
    return float(((region[1] - region[0])[moving] / d[moving]).min() / horizon)


class CachedJointUtils:
    """gymnasium-robotics' mujoco_utils, with ``robot_get_obs`` read from cached addresses.

    The stock call looks up each of the robot's joints by name on every step
    (about 30% of a Fetch step); the addresses never change, so we look them
    up once. Same values, bit for bit (tests/test_fetch_tasks.py checks it).
    """

    def __init__(self, utils, model, joint_names):
        import mujoco

        self._wrapped = utils
        names = [n for n in joint_names if n.startswith("robot")]
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        one_dof = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        if not all(model.jnt_type[i] in one_dof for i in ids):
            raise ValueError("CachedJointUtils handles hinge and slide joints only")
        self._qpos = np.array([model.jnt_qposadr[i] for i in ids])
        self._qvel = np.array([model.jnt_dofadr[i] for i in ids])

    def robot_get_obs(self, model, data, joint_names):
        return data.qpos[self._qpos], data.qvel[self._qvel]

    def __getattr__(self, name):
        return getattr(self._wrapped, name)


_COMPILED_MODELS: dict[tuple, object] = {}  # this process's compiled Fetch models: (xml, width, height) -> MjModel


class DynamicGoalMixin(GoalFreeObservation):
    """What the three Fetch tasks share: the moving goal, the paper's rewards, success.

    Subclasses provide ``_new_law()`` (this episode's law) and ``_start_goal()``.
    """

    terminates_on_success = False  # Fetch episodes run to the horizon

    def _initialize_simulation(self):
        """gymnasium-robotics' own, except that the envs of one process share one compiled model per file.

        A run holds four Fetch envs (two to train, two to test); each compiled
        model (meshes included) is ~20 MB, the per-env state (``MjData``) ~0.5 MB.
        The physics only reads the model. What writes it is the same for every
        env (``_env_setup``'s mocap welds, the offscreen size, part of the key)
        or render-only and re-set before each frame (the target site), so
        observations stay bit-for-bit those of separately built envs
        (``tests/test_fetch_tasks.py``).
        """
        mujoco, utils = robotics.mujoco_bindings(self), robotics.mujoco_utils(self)
        key = (self.fullpath, self.width, self.height)
        if key not in _COMPILED_MODELS:
            model = mujoco.MjModel.from_xml_path(self.fullpath)
            model.vis.global_.offwidth = self.width
            model.vis.global_.offheight = self.height
            _COMPILED_MODELS[key] = model
        self.model = _COMPILED_MODELS[key]
        self.data = mujoco.MjData(self.model)
        robotics.set_model_names(self, utils.MujocoModelNames(self.model))
        robotics.env_setup(self, self.initial_qpos)
        self.initial_time = self.data.time
        self.initial_qpos = np.copy(self.data.qpos)
        self.initial_qvel = np.copy(self.data.qvel)

    def _setup(self, parent, velocity, reward_type, distance_threshold, freeze, goal_start, horizon, kwargs):
        """Validate the shared parameters, build the Fetch parent, and record the arguments for pickling."""
        self.velocity = check_positive("velocity", velocity)
        self.reward_type = check_reward_type(reward_type)
        self.distance_threshold = check_positive("distance_threshold", distance_threshold, allow_zero=True)
        self.freeze = check_choice("freeze", freeze, FREEZES)
        self.goal_start = check_choice("goal_start", goal_start, GOAL_STARTS)
        self.horizon = check_integer("horizon", horizon)
        self._law = None
        self._reached = False
        self._achieved = None  # the achieved goal now (after the last reset or step), for the re-checked freeze
        self._steps = 0
        parent.__init__(self, reward_type="sparse", **kwargs)
        robotics.check_instance(self)
        self.reward_type = reward_type  # the parent sets its own reward type and threshold
        self.distance_threshold = float(distance_threshold)
        self._cache_joints()
        EzPickle.__init__(self, **self._constructor_arguments(), **kwargs)

    def _constructor_arguments(self) -> dict:
        """The task's own constructor parameters by name, as this env holds them: each task keeps every parameter
        under its own name, so an unpickled env (``EzPickle``) is built again from the same values."""
        parameters = inspect.signature(type(self).__init__).parameters.values()
        return {p.name: getattr(self, p.name) for p in parameters if p.name != "self" and p.kind in (
            p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}

    def _cache_joints(self):
        utils = CachedJointUtils(robotics.mujoco_utils(self), self.model, robotics.model_names(self).joint_names)
        robotics.set_mujoco_utils(self, utils)

    @property
    def goal_law(self):
        return self._law

    # GoalEnv API -----------------------------------------------------------------
    def compute_reward(self, achieved_goal, goal, info):
        d = goal_distance(achieved_goal, goal)
        return reward_from_distance(d, self.distance_threshold, self.reward_type)

    def _is_success(self, achieved_goal, desired_goal):
        return is_success(goal_distance(achieved_goal, desired_goal), self.distance_threshold).astype(np.float32)

    # the moving goal ------------------------------------------------------------
    def _sample_goal(self):
        self._law = self._new_law()
        self._reached = False
        return self._start_goal()

    def _goal_moves(self) -> bool:
        """Whether the goal moves at the start of this step (the freeze, module docstring)."""
        if self.freeze == "permanent":
            return not self._reached
        if self.freeze == "recheck":
            return not bool(is_success(goal_distance(self._achieved, self.goal), self.distance_threshold))
        return True

    def step(self, action):
        if self._goal_moves():
            self.goal = self._law.forward(self.goal, 1)
        obs, reward, terminated, truncated, info = super().step(action)
        self._reached = self._reached or bool(info["is_success"])
        self._achieved = obs["achieved_goal"].copy()
        self._steps += 1
        info["goal_law"] = self._law
        return obs, reward, terminated, truncated or self._steps >= self.horizon, info

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        self._achieved = obs["achieved_goal"].copy()
        self._steps = 0
        info["goal_law"] = self._law
        return obs, info



class LineGoalMixin(DynamicGoalMixin):
    """A goal on a straight line from near ``_anchor()``: the companion's start, or ours kept inside ``REGION``."""

    REGION: tuple[np.ndarray, np.ndarray]
    DIRECTIONS = {"companion": (0.0, 1.0, 0.0), "ours": (0.0, 1.0, 0.0)}  # direction=None: the goal_start's axis

    def _init_line(self, direction, start_jitter, goal_start):
        self.direction = None if direction is None else check_direction(direction)  # the parameter, as given
        self.axis = self.direction or check_direction(self.DIRECTIONS.get(goal_start, (0.0, 1.0, 0.0)))
        self.start_jitter = check_positive("start_jitter", start_jitter, allow_zero=True)

    def _anchor(self) -> np.ndarray:
        return self.initial_gripper_xpos[:3].copy()

    def _new_law(self):
        return LineLaw(self.axis, self.velocity)

    def _companion_goal(self, xy_jitter: np.ndarray) -> np.ndarray:
        """The companion code's start: anchor + U(-jitter, jitter) in x and y; the height is the subclass's."""
        goal = self._anchor().copy()
        goal[:2] += xy_jitter
        return goal

    def _start_goal(self):
        if self.goal_start == "companion":
            return self._companion_goal(self.np_random.uniform(-self.start_jitter, self.start_jitter, 2))
        travel = self.velocity * self.horizon
        jitter = np.array([self.start_jitter, self.start_jitter, 0.0])
        try:
            return fit_line_start(self.np_random, self._anchor(), jitter, self.axis, travel, self.REGION)
        except ValueError:
            vmax = max_line_velocity(self.axis, self.REGION, self.horizon)
            raise ValueError(
                f"{type(self).__name__}: velocity {self.velocity} moves the goal {travel:.3f} m in "
                f"{self.horizon} steps along {self.axis}, beyond the reachable workspace; "
                f"valid range (0, {vmax:.4f}]"
            ) from None
