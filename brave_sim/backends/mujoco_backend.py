"""The simulated arm: the MuJoCo twin behind the same interface as the real arm.

`command()` writes servo targets, `advance(dt)` steps the physics (in one C call per 10 ms
slice, updating the grasp verdict between slices), `read()` returns the joint state at the
physics time. Everything is deterministic for a seed.
"""
from __future__ import annotations

import numpy as np

from brave_sim.backends.base import ArmBackend
from brave_sim.errors import BraveError
from brave_sim.interfaces import JOINTS, ArmState
from brave_sim.sim.physics import ArmPhysics, load_physics
from brave_sim.sim.task import STATUS_DT, GraspTask


class MujocoBackend(ArmBackend):
    """The BRAVE arm's MuJoCo twin with a grasp task (object on the table, verdict)."""

    name = "sim"

    def __init__(self, object: str = "cup", seed: int = 0, physics_dt: float = 0.002,
                 time_limit: float = 60.0, candidates: int = 1):
        if not 0.0 < float(physics_dt) <= 0.01:
            raise BraveError(f"physics_dt must be between 0 and 0.01 s, got {physics_dt}.")
        self.object = object
        self.seed = int(seed)
        self.physics_dt = float(physics_dt)
        self.time_limit = float(time_limit)
        self.candidates = int(candidates)
        self._physics: ArmPhysics = load_physics(object, choice=self.candidates > 1)
        self._physics.model.opt.timestep = self.physics_dt
        self._ctrl_range = self._physics.ctrl_ranges()
        self._ctrl_low, self._ctrl_high = self._ctrl_range[:, 0].copy(), self._ctrl_range[:, 1].copy()
        self._ctrl = self._physics.data.ptr.ctrl
        self._slice_steps = max(1, int(round(STATUS_DT / self.physics_dt)))
        self.reset(self.seed)

    # ------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: arm at home, object placed from `seed` (default: the last one)."""
        if seed is not None:
            self.seed = int(seed)
        if not hasattr(self, "_task"):
            self._task = GraspTask(time_limit=self.time_limit, random=self.seed, candidates=self.candidates)
        self._task.random.seed(self.seed)  # same task object: callers may hold it
        with self._physics.reset_context():
            self._task.initialize_episode(self._physics)
        self._pending_s = 0.0
        self._closed = False

    @property
    def physics(self) -> ArmPhysics:
        return self._physics

    @property
    def task(self) -> GraspTask:
        return self._task

    def candidate_positions(self) -> np.ndarray:
        """Where the goal-selection task's candidates are now, in yaw order (the twin's vision)."""
        return self._task.candidate_positions(self._physics)

    def task_status(self) -> dict:
        """The grasp verdict: {success, failed, reason, lifted_height, held_s, ...}."""
        return self._task.status(self._physics)

    # ------------------------------------------------------------ ArmBackend
    def command(self, targets: np.ndarray) -> None:
        """Set the 7 servo targets (rad, JOINTS order), clipped to each servo's range."""
        targets = np.asarray(targets, dtype=float)
        if targets.shape != (len(JOINTS),) or not np.isfinite(targets).all():
            raise ValueError(f"targets must be {len(JOINTS)} finite angles in radians, got {targets!r}")
        # straight into MuJoCo's ctrl buffer: this runs every control period
        np.minimum(np.maximum(targets, self._ctrl_low), self._ctrl_high, out=self._ctrl)

    def read(self) -> ArmState:
        p = self._physics
        return ArmState(
            t=float(p.data.time),
            positions=p.joint_angles(),
            velocities=p.joint_velocities(),
            ok=not self._closed,
            flags={"grasped": p.object_grasped(), "object_height": p.object_height()},
        )

    def advance(self, dt: float) -> None:
        """Step the physics by `dt` seconds (rounded to whole timesteps; the remainder carries
        over to the next call, so many small advances keep pace with the caller's clock)."""
        if dt <= 0:
            return
        self._pending_s += float(dt)
        steps = int(self._pending_s / self.physics_dt + 1e-9)
        self._pending_s -= steps * self.physics_dt
        while steps > 0:
            n = min(steps, self._slice_steps)
            self._physics.step_n(n)
            self._task.update_status(self._physics)
            steps -= n

    def safe(self) -> None:
        """Hold every joint where it is now; a digit touching the object keeps its target, so
        the grip keeps squeezing (holding it at its current angle would let the object fall)."""
        p = self._physics
        hold = np.clip(p.joint_angles(), self._ctrl_range[:, 0], self._ctrl_range[:, 1])
        touching = p.fingertip_contacts()
        for i, joint in enumerate(JOINTS):
            if touching.get(joint, False):
                hold[i] = p.data.ctrl[i]
        p.data.ctrl[:] = hold

    def close(self) -> None:
        self._closed = True

    # ------------------------------------------------------------ helpers
    @property
    def time(self) -> float:
        return float(self._physics.data.time)

    def targets(self) -> np.ndarray:
        """The targets currently commanded (after clipping)."""
        return self._physics.data.ctrl.copy()
