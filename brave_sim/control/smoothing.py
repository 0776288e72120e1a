"""Jerk-limited smoothing of the target stream with ruckig, before anything reaches an arm.

One `ruckig.Ruckig` for all seven DOF, updated every control period: whatever the HITL law or
a voice pose asks, the back-end only sees motion within velocity, acceleration and jerk limits.
"""
from __future__ import annotations

import numpy as np
import ruckig

from brave_sim.control.limits import JointLimits
from brave_sim.interfaces import JOINTS


class TrajectorySmoother:
    """Online trajectory generation toward the latest targets (ruckig position interface)."""

    def __init__(self, limits: JointLimits, period_s: float = 0.01,
                 initial: np.ndarray | None = None):
        n = len(JOINTS)
        self.limits = limits
        self.period_s = float(period_s)
        self._otg = ruckig.Ruckig(n, self.period_s)
        self._inp = ruckig.InputParameter(n)
        self._out = ruckig.OutputParameter(n)
        start = limits.clip(np.zeros(n) if initial is None else np.asarray(initial, float))
        self._inp.current_position = start.tolist()
        self._inp.current_velocity = [0.0] * n
        self._inp.current_acceleration = [0.0] * n
        self._inp.target_position = start.tolist()
        self._inp.target_velocity = [0.0] * n
        self._inp.target_acceleration = [0.0] * n
        self._inp.max_velocity = limits.max_velocity.tolist()
        self._inp.max_acceleration = limits.max_acceleration.tolist()
        self._inp.max_jerk = limits.max_jerk.tolist()
        self._last_goal = start.tolist()
        self._at_rest = False
        self.jerk = np.zeros(n)

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self._inp.current_position, float)

    @property
    def velocity(self) -> np.ndarray:
        return np.asarray(self._inp.current_velocity, float)

    @property
    def acceleration(self) -> np.ndarray:
        return np.asarray(self._inp.current_acceleration, float)

    def update(self, targets: np.ndarray) -> np.ndarray:
        """Advance one control period toward `targets`; returns the new smoothed positions."""
        goal = self.limits.clip(np.asarray(targets, float)).tolist()
        if goal != self._last_goal:
            self._inp.target_position = goal
            self._last_goal = goal
            self._at_rest = False
        elif self._at_rest:  # arrived and the goal stands: ruckig would return the same state
            self.jerk = np.zeros(len(JOINTS))
            return self.position
        result = self._otg.update(self._inp, self._out)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise RuntimeError(f"ruckig could not plan a trajectory ({result})")
        self.jerk = np.asarray(self._out.new_jerk, float)
        self._out.pass_to_input(self._inp)
        self._at_rest = (result == ruckig.Result.Finished
                         and not any(self._inp.current_velocity)
                         and not any(self._inp.current_acceleration))
        return self.position

    def reset(self, positions: np.ndarray) -> None:
        """Restart at rest at `positions` (e.g. measured after a fault)."""
        start = self.limits.clip(np.asarray(positions, float)).tolist()
        n = len(JOINTS)
        self._inp.current_position = start
        self._inp.current_velocity = [0.0] * n
        self._inp.current_acceleration = [0.0] * n
        self._inp.target_position = start
        self._last_goal = list(start)
        self._at_rest = False
