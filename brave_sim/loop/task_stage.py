"""The task stage of the loop: the simulated user (a model) observes and acts, the grasp is judged.

At each decision the user sees the arm (its pose, the mode, whether it stopped, the decision
shown, the grasp) and picks the intent it imagines and the words it says. After each tick the
task is judged: the twin's own grasp task, or on a real arm (no object sensing) the user's
plan being done. The episode ends on success + linger, failure, or the timeout.
"""
from __future__ import annotations

from brave_sim.interfaces import GraspJudge
from brave_sim.record import jsonable
from brave_sim.sim.user import Observation


class TaskStage:
    """The user model's turn and the grasp's outcome for one episode."""

    def __init__(self, user, backend, events, timeout_s: float, linger_s: float, goal: int | None = None):
        self.user, self.backend, self.events = user, backend, events
        #: goal selection: which candidate (yaw order) the user wants (None: one object)
        self.goal = goal
        self.timeout_s, self.linger_s = timeout_s, linger_s
        self.intent = "idle"  # what the user imagines now
        self.time_to_grasp: float | None = None
        self.status: dict = {}
        self._judge = isinstance(backend, GraspJudge)  # the twin sees the object
        self._physics = getattr(backend, "physics", None)

    def user_turn(self, t: float, state, decision, mode: str, stopped: bool) -> str:
        """The user observes the arm and acts; returns the intent it imagines from now on."""
        physics = self._physics
        grasped = bool(physics.object_grasped()) if physics is not None else False
        self.user.observe(Observation(t, state.positions.copy(), mode, stopped, grasped,
                                      decision.label if decision is not None else "idle",
                                      state.velocities.copy()))
        new = self.user.act(t)
        for event in self.user.events:
            self.events.log(event)
        self.user.events.clear()
        if new != self.intent:
            self.events.log({"event": "intent", "t": t, "intent": new, "phase": self.user.phase})
        self.intent = new
        return new

    def over(self, t: float) -> bool:
        """Judge the task at `t`; True once the episode should end."""
        if self._judge:
            status = self.backend.task_status()
        else:  # a real arm cannot see the object: the user's plan being done is the outcome
            status = {"success": self.user.done, "failed": False,
                      "reason": "user plan completed (no object sensing)" if self.user.done else ""}
        self.status = status
        if status.get("success") and self.time_to_grasp is None:
            self.time_to_grasp = t
            self.events.log({"event": "task_success", "t": t, **jsonable(status)})
        if status.get("failed"):
            self.events.log({"event": "task_failed", "t": t, **jsonable(status)})
            return True
        if self.time_to_grasp is None:
            return t >= self.timeout_s - 1e-9
        return t >= self.time_to_grasp + self.linger_s - 1e-9
