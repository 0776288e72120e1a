"""Joint ranges and motion limits of the arm, in JOINTS order, so every stage clips alike.

Defaults describe the 3D-printed BRAVE arm (servo ranges); the loop replaces them with the
ranges the twin's MJCF declares when the MuJoCo back-end is used (`JointLimits.from_physics`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brave_sim.interfaces import JOINTS


@dataclass(frozen=True)
class JointLimits:
    """Position range (rad) and velocity / acceleration / jerk limits (rad/s^n) per joint."""

    lower: np.ndarray
    upper: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_jerk: np.ndarray

    def __post_init__(self):
        for name in ("lower", "upper", "max_velocity", "max_acceleration", "max_jerk"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (len(JOINTS),):
                raise ValueError(f"JointLimits.{name} must have shape ({len(JOINTS)},)")
            object.__setattr__(self, name, value)
        if np.any(self.lower >= self.upper):
            raise ValueError("JointLimits: every lower bound must be below its upper bound")

    def clip(self, positions: np.ndarray) -> np.ndarray:
        """`np.clip(positions, lower, upper)` (the same values, NaN kept; without clip's
        per-call dispatch, as this runs every tick)."""
        return np.minimum(np.maximum(positions, self.lower), self.upper)

    @classmethod
    def default(cls) -> "JointLimits":
        lower = np.array([-1.57, 0.0] + [0.0] * 5)
        upper = np.array([1.57, 1.57] + [1.4] * 5)
        vel = np.array([1.5, 1.5] + [3.0] * 5)
        return cls(lower, upper, vel, vel * 4.0, vel * 40.0)

    def with_ranges(self, lower, upper) -> "JointLimits":
        return JointLimits(np.asarray(lower, float), np.asarray(upper, float),
                           self.max_velocity, self.max_acceleration, self.max_jerk)

    def with_velocity(self, max_velocity, accel_per_vel: float = 4.0,
                      jerk_per_vel: float = 40.0) -> "JointLimits":
        """Limits whose acceleration and jerk scale with the given servo speeds."""
        vel = np.asarray(max_velocity, float)
        return JointLimits(self.lower, self.upper, vel, vel * accel_per_vel, vel * jerk_per_vel)
