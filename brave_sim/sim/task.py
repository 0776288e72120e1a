"""The grasp task: put an object on the table, judge whether the arm lifts and holds it.

In the style of dm_control's suite: `GraspTask` owns episode set-up, observation, reward and
the verdict (`status()`); `grasp()` is the factory of a ready `control.Environment`.
"""
from __future__ import annotations

import collections
import math

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_control.utils import rewards

from brave_sim.interfaces import FINGERS, JOINTS
from brave_sim.sim.kinematics import elbow_for_palm_height, PALM_CLEARANCE_M
from brave_sim.sim.physics import ArmPhysics, load_physics

#: The arm's pose at the start of an episode: facing forward, hand raised and open.
HOME_POSE = np.zeros(len(JOINTS))

LIFT_THRESHOLD_M = 0.05   # success: lifted at least this much ...
HOLD_S = 1.0              # ... and held that long, continuously, by thumb + a finger
LIFTED_ONCE_M = 0.02      # from this height on, losing the object counts as a drop
LOST_CONTACT_S = 0.10     # a lifted object out of the hand this long has been dropped
KNOCKED_OVER_RAD = 1.0    # an object tilted this far has been knocked over
PLACE_YAW_RAD = 0.9       # objects are placed within +-this of straight ahead ...
PLACE_RADIAL_M = 0.008    # ... and within +-this of the hand's reach radius
STATUS_DT = 0.01          # how often a back-end updates the verdict (s)
# a goal-selection task (candidates > 1) places every candidate at the reach radius ...
CHOICE_YAW_RAD = 1.2      # ... within +-this of straight ahead,
CHOICE_MIN_YAW_RAD = 0.3  # ... none straight ahead (no pose at the home base angle reaches one),
CHOICE_SPACING_RAD = 0.55 # ... and this far apart (the open hand lowered on one misses the next)
PARKED_XY = ((-0.2, 0.30), (-0.2, -0.30), (-0.12, 0.38))  # unused distractors: behind the stand


class _SuiteStyleTask(control.Task):
    """What dm_control.suite.base.Task gives (a seeded RandomState, actions = actuator
    controls), without importing `dm_control.suite`, which loads every suite domain (~0.5 s)."""

    def __init__(self, random=None):
        if not isinstance(random, np.random.RandomState):
            random = np.random.RandomState(random)
        self._random = random

    @property
    def random(self) -> np.random.RandomState:
        return self._random

    def action_spec(self, physics):
        return dm_mujoco.action_spec(physics)

    def initialize_episode(self, physics) -> None:
        self.after_step(physics)

    def before_step(self, action, physics) -> None:
        physics.set_control(action)

    def after_step(self, physics) -> None:
        pass


class GraspTask(_SuiteStyleTask):
    """Lift the object at least 5 cm and hold it for 1 s, holding it by friction alone."""

    def __init__(self, time_limit: float = 30.0, random=None, lift_threshold: float = LIFT_THRESHOLD_M,
                 hold_s: float = HOLD_S, candidates: int = 1):
        self.time_limit = float(time_limit)
        #: objects on the table: 1 (today's task) or a goal selection among 2-4 cups, where
        #: "object" is the one the user wants and lifting another one fails the task
        self.candidates = int(candidates)
        self.target_index = 0  # the goal's place among the candidates, in yaw order
        self._placed: list[int] = []  # per candidate in yaw order: -1 "object", k distractor k
        self.lift_threshold = float(lift_threshold)
        self.hold_s = float(hold_s)
        self._reach_radius = None
        super().__init__(random=random)
        self._reset_status(0.0)

    # ------------------------------------------------------------ episode
    def reach_radius(self, physics: ArmPhysics) -> float:
        """Distance from the base axis at which the open hand closes around an object."""
        if self._reach_radius is None:
            top = physics.object_rest_height * 2.0
            elbow = elbow_for_palm_height(physics, 0.0, top + PALM_CLEARANCE_M)
            saved = physics.data.qpos.copy()
            physics.data.qpos[physics._index["qpos"]] = [0.0, elbow, 0, 0, 0, 0, 0]
            physics.forward()
            self._reach_radius = float(np.hypot(*physics.hand_position()[:2]))
            physics.data.qpos[:] = saved
            physics.forward()
        return self._reach_radius

    def initialize_episode(self, physics: ArmPhysics) -> None:
        """Arm at HOME_POSE; the object upright at a random reachable place on the table."""
        physics.data.qpos[physics._index["qpos"]] = HOME_POSE
        physics.data.ctrl[:] = HOME_POSE
        if self.candidates > 1:
            self._place_candidates(physics)
        else:
            radius = self.reach_radius(physics) + self.random.uniform(-PLACE_RADIAL_M, PLACE_RADIAL_M)
            direction = self.random.uniform(-PLACE_YAW_RAD, PLACE_YAW_RAD)
            turn = direction + self.random.uniform(-0.2, 0.2)  # the box's faces roughly square on
            physics.set_object_pose((radius * math.cos(direction), radius * math.sin(direction)), turn)
        self._reset_status(physics.data.time)
        super().initialize_episode(physics)

    def _place_candidates(self, physics: ArmPhysics) -> None:
        """Draw the candidates' directions (spaced, none straight ahead) and which one is the goal."""
        n = self.candidates
        if n > physics.distractor_count + 1:
            raise ValueError(f"the scene holds {physics.distractor_count + 1} candidates, not {n}")
        for _ in range(10_000):
            yaws = np.sort(self.random.uniform(-CHOICE_YAW_RAD, CHOICE_YAW_RAD, n))
            if np.all(np.abs(yaws) >= CHOICE_MIN_YAW_RAD) and np.all(np.diff(yaws) >= CHOICE_SPACING_RAD):
                break
        else:  # pragma: no cover - the constants leave room for four
            raise ValueError(f"no placement of {n} candidates found")
        self.target_index = int(self.random.randint(n))
        reach = self.reach_radius(physics)
        self._placed, k = [], 0
        for i, yaw in enumerate(yaws):
            radius = reach + self.random.uniform(-PLACE_RADIAL_M, PLACE_RADIAL_M)
            xy = (radius * math.cos(yaw), radius * math.sin(yaw))
            if i == self.target_index:
                physics.set_object_pose(xy, yaw)
                self._placed.append(-1)
            else:
                physics.set_distractor_pose(k, xy, yaw)
                self._placed.append(k)
                k += 1
        for j in range(k, physics.distractor_count):
            physics.set_distractor_pose(j, PARKED_XY[j])

    def candidate_positions(self, physics: ArmPhysics) -> np.ndarray:
        """(candidates, 3) where each candidate is now, in the yaw order they were placed in
        (what the twin's vision gives a control design; which one is the goal it is not told)."""
        if self.candidates == 1:
            return physics.object_position()[None, :]
        others = physics.distractor_positions()
        return np.array([physics.object_position() if k < 0 else others[k] for k in self._placed])

    def _reset_status(self, t: float) -> None:
        self._last_t = t
        self._held_s = 0.0
        self._max_height = 0.0
        self._lifted = False
        self._lost_s = 0.0
        self._verdict = None  # (success, failed, reason) once decided

    # ------------------------------------------------------------ verdict
    def update_status(self, physics: ArmPhysics) -> None:
        """Fold the time since the last call into the verdict (call every ~10 ms)."""
        t = float(physics.data.time)
        dt, self._last_t = max(0.0, t - self._last_t), t
        if self._verdict is not None:
            return
        height = physics.object_height()
        contacts = physics.contact_summary()
        grasped = physics.is_grasp(contacts["fingers"])
        touching = contacts["hand"]
        self._max_height = max(self._max_height, height)
        if height >= self.lift_threshold and grasped:
            self._held_s += dt
        else:
            self._held_s = 0.0
        if grasped and height >= LIFTED_ONCE_M:
            self._lifted = True
        if grasped and height < 0.005:
            self._lifted = False  # set back down while still held: not a drop
        self._lost_s = self._lost_s + dt if (self._lifted and not touching) else 0.0
        pos = physics.object_position()
        if self._held_s >= self.hold_s - 1e-9:
            self._verdict = (True, False, f"lifted {100 * height:.1f} cm and held {self.hold_s:.1f} s")
        elif self._lifted and self._lost_s >= LOST_CONTACT_S:
            self._verdict = (False, True, "dropped: the object left the hand")
        elif self._lifted and height < 0.005 and not grasped:
            self._verdict = (False, True, "dropped: the object slipped back onto the table")
        elif self.candidates > 1 and np.any(physics.distractor_heights() >= LIFTED_ONCE_M):
            self._verdict = (False, True, "lifted the wrong object")
        elif physics.object_tilt() > KNOCKED_OVER_RAD:
            self._verdict = (False, True, "knocked over")
        elif pos[2] < -0.05:
            self._verdict = (False, True, "fell off the table")
        elif t >= self.time_limit:
            self._verdict = (False, True, "timeout")

    def status(self, physics: ArmPhysics) -> dict:
        """{success, failed, reason, lifted_height (m, now), held_s} plus max_height, grasped."""
        success, failed, reason = self._verdict or (False, False, "in progress")
        return {
            "success": success,
            "failed": failed,
            "reason": reason,
            "lifted_height": physics.object_height(),
            "held_s": self._held_s,
            "max_height": self._max_height,
            "grasped": physics.object_grasped(),
        }

    # ------------------------------------------------------------ RL interface
    def after_step(self, physics: ArmPhysics) -> None:
        self.update_status(physics)

    def get_observation(self, physics: ArmPhysics) -> collections.OrderedDict:
        contacts = physics.fingertip_contacts()
        obs = collections.OrderedDict()
        obs["joint_angles"] = physics.joint_angles()
        obs["joint_velocities"] = physics.joint_velocities()
        obs["object_position"] = physics.object_position()
        obs["object_height"] = np.array([physics.object_height()])
        obs["contacts"] = np.array([float(contacts[f]) for f in FINGERS])
        return obs

    def get_reward(self, physics: ArmPhysics) -> float:
        """1 when lifted past the threshold while grasped, shaped linearly below it."""
        if not physics.object_grasped():
            return 0.0
        return float(rewards.tolerance(physics.object_height(), bounds=(self.lift_threshold, np.inf),
                                       margin=self.lift_threshold, sigmoid="linear"))

    def get_termination(self, physics: ArmPhysics):
        if self._verdict is None:
            return None
        return 1.0 if self._verdict[0] else 0.0


def grasp(object: str = "cup", time_limit: float = 30.0, random=None,
          control_timestep: float = 0.02, candidates: int = 1) -> control.Environment:
    """A dm-control Environment: the arm, the table and `object` (`candidates` > 1: among that
    many cups, one the goal); actions are the 7 targets."""
    physics = load_physics(object, choice=candidates > 1)
    task = GraspTask(time_limit=time_limit, random=random, candidates=candidates)
    return control.Environment(physics, task, time_limit=time_limit,
                               control_timestep=control_timestep)
