"""The control stage of the loop: the HITL law (decisions and words) and ruckig smoothing.

Decisions step the controller, a heard word is handled with the smoother's position as the
"hold" pose, and each tick the controller's targets go through ruckig into one smooth joint
command. `intents` pairs every stepped decision with what the user wanted, for the summary's
HITL accuracy. A heard word's answer is typed: a `Correction` for a "yes"/"no" (what the
decision stage learns from), an `Answer` for every other change, None for no change.
"""
from __future__ import annotations

import numpy as np

from brave_sim.control.hitl import MODES
from brave_sim.interfaces import Answer, ArmDriver, Correction


class ControlStage:
    """HITLController + TrajectorySmoother, as one tick uses them."""

    def __init__(self, controller, smoother, events, recorder=None, design=None):
        self.controller, self.smoother, self.events, self.recorder = controller, smoother, events, recorder
        #: the control design (brave_sim.control.designs): hears every word (a voice gate)
        self.design = design
        self._drives = isinstance(design, ArmDriver)
        self.intents: list[str] = []  # the user's intent at each decision the controller stepped

    @property
    def mode(self) -> str:
        return self.controller.mode

    @property
    def stopped(self) -> bool:
        return self.controller.stopped

    @property
    def mode_index(self) -> int:
        return MODES.index(self.controller.mode)

    def step(self, decision, intent: str) -> None:
        self.controller.step(decision)
        self.intents.append(intent)

    def handle(self, command, t: float) -> Answer | None:
        """The law's answer to a word (mode switch, stop, nudge, correction...), or None."""
        answer = self.controller.handle(command, hold=self.smoother.position)
        if self.design is not None:
            self.design.hear(command, t)
        if answer is None:
            return None
        event = dict(answer, t=t)
        if event["event"] == "correction":
            return Correction(event, decoded=event["decoded"], accepted=bool(event["accepted"]))
        return Answer(event)

    def log(self, answer: Answer | None, command, t: float) -> None:
        if answer is None:
            return
        self.events.log(answer.event)
        if self.recorder is not None:
            self.recorder.text(t, "control/events", f"{answer.kind}: {command.word}")

    def command(self, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """The controller's targets (a design that drives the arm itself, goal selection: its
        own) and ruckig's next smoothed positions toward them."""
        if self._drives:
            targets = self.design.drive(t, self.smoother.position)
        else:
            targets = self.controller.targets
        return targets, self.smoother.update(targets)
