"""The BRAVE human-in-the-loop control law and the voice-driven DOF mode machine.

theta(t+1) = theta(t) + K_a * a(t) + K_h * H(t), applied once per decision to the joints of
the active mode; a(t) in {-1, 0, +1} is the decoded action, H(t) the summed voice nudges since
the last decision. "yes"/"no" confirm or reject the decoded action (the paper's Algorithm 1):
a rejection cancels the whole decoded action at once (every step of one run of a movement
label, from its first decision on; `reject_window_s` caps how far back, None = the whole
action) and vetoes the label until the decoder changes its mind; both are kept as labelled
corrections. The word is heard a second or more after the action it objects to, so the action
judged is the last one that had begun when the user saw what it objects to (utterance end, i.e.
command time minus its recognition latency, minus `word_s`, minus the user's `reaction_s`),
not one the decoder started since. Each decision's step is logged (`outcomes`) so the accuracy of what was
finally executed can be counted. "stop" freezes every target and outranks all.

Optional step halving (`nudge_halving`, off by default): the voice step of a joint starts at
K_h and halves each time a nudge reverses that joint's previous nudge (a bisection on the
target), down to `nudge_min` × K_h; a mode switch (unless `nudge_reset_on_mode` is off), or
`nudge_reset_s` without a nudge of that joint, restores K_h. A fixed step larger than twice the user's tolerance can hop over the
target for ever; a halving one cannot. Every nudge's step is logged (`nudge_log`, the event).
With `nudge_growth` > 1 (off: 1) the step also grows back: from the third nudge in a row the
same way (two steps taken without crossing the target, so it is at least two steps off) each
one multiplies the step by `nudge_growth`, up to K_h (as Rprop adapts its step), so a small
step left from one target does not crawl to the next. With `nudge_reset_on_pose` (off) a pose
word restores K_h for every joint: the lift after the grip is a new sub-task, and a step halved
while placing the elbow for the reach would otherwise crawl through it.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from brave_sim.control.limits import JointLimits
from brave_sim.control.poses import POSES, pose_angles
from brave_sim.control.travel import TravelLedger
from brave_sim.interfaces import JOINTS, Command, Decision

#: Decoded steps of one label closer than this (s) are one action: a "no" cancels them all.
RUN_GAP_S = 0.2

#: Which target-vector entries each DOF mode moves.
MODE_JOINTS: dict[str, tuple[int, ...]] = {
    "base": (0,),
    "elbow": (1,),
    "fingers": tuple(range(2, len(JOINTS))),
}
MODES: tuple[str, ...] = tuple(MODE_JOINTS)


def hitl_update(theta: np.ndarray, action: int, feedback: float, ka: float, kh: float,
                joints: tuple[int, ...], limits: JointLimits) -> np.ndarray:
    """One step of the paper's law on `joints`, clipped to the joint ranges (pure function)."""
    new = np.array(theta, dtype=float)
    idx = list(joints)
    new[idx] = new[idx] + ka * float(action) + kh * float(feedback)
    return limits.clip(new)


@dataclass(frozen=True)
class Correction:
    """A labelled correction: the user confirmed or rejected a decoded label at time t."""

    t: float
    mode: str
    decoded: str
    accepted: bool


class HITLController:
    """Holds the joint targets and the mode; turns decisions and voice commands into targets."""

    def __init__(self, ka: float, kh: float, limits: JointLimits,
                 initial: np.ndarray | None = None, mode: str = "base",
                 reject_window_s: float | None = None, word_s: float = 0.6,
                 reaction_s: float = 0.35, run_gap_s: float = RUN_GAP_S,
                 nudge_halving: bool = False, nudge_min: float = 0.125,
                 nudge_reset_s: float | None = 3.0, nudge_reset_on_mode: bool = True,
                 nudge_growth: float = 1.0, nudge_reset_on_pose: bool = False):
        if mode not in MODE_JOINTS:
            raise ValueError(f"unknown mode {mode!r}")
        if not 0 < nudge_min <= 1:
            raise ValueError("nudge_min must be a fraction of K_h in (0, 1]")
        if not nudge_growth >= 1:
            raise ValueError("nudge_growth must be >= 1 (1: the step never grows back)")
        self.ka, self.kh, self.limits = float(ka), float(kh), limits
        start = limits.lower * 0 if initial is None else np.asarray(initial, float)
        self._targets = limits.clip(start)
        self.mode = mode
        self.stopped = False
        self._pending_h = 0.0
        self.reject_window_s = None if reject_window_s is None else float(reject_window_s)
        self.word_s, self.reaction_s, self.run_gap_s = float(word_s), float(reaction_s), float(run_gap_s)
        #: decoded actions, newest last: {label, start, last, steps: [(t, delta, outcome index)]}
        self._runs: deque[dict] = deque(maxlen=64)
        #: per decision: [t, decoded label, action applied (-1/0/1), nudge sum H, cancelled]
        self.outcomes: list[list] = []
        self._veto: str | None = None
        self.corrections: list[Correction] = []
        self.nudge_halving, self.nudge_min = bool(nudge_halving), float(nudge_min)
        self.nudge_reset_s = None if nudge_reset_s is None else float(nudge_reset_s)
        self.nudge_reset_on_mode = bool(nudge_reset_on_mode)
        self.nudge_growth = float(nudge_growth)
        self.nudge_reset_on_pose = bool(nudge_reset_on_pose)
        n = len(self._targets)
        #: per joint: the voice step now (rad), the sign and time of its last nudge
        self._step = np.full(n, self.kh)
        self._last_sign = np.zeros(n, dtype=int)
        self._same_way = np.zeros(n, dtype=int)  # nudges in a row the same way, this one included
        self._last_nudge_t = np.full(n, -np.inf)
        #: per nudge: [t, mode, sign, step used (rad)]
        self.nudge_log: list[list] = []
        #: applied target travel per source (who moved the arm; brave_sim.control.travel)
        self.travel = TravelLedger()

    @property
    def targets(self) -> np.ndarray:
        return self._targets.copy()

    @property
    def active_joints(self) -> tuple[int, ...]:
        return MODE_JOINTS[self.mode]

    # ------------------------------------------------------------ voice
    def handle(self, command: Command, hold: np.ndarray | None = None) -> dict | None:
        """Apply one voice command; returns an event dict describing what changed (or None).

        `hold` is where the arm is now (the smoothed position): "stop" freezes targets there.
        """
        kind, t = command.kind, command.t
        if kind == "stop":
            self.stopped = True
            self._pending_h = 0.0
            if hold is not None:
                self._targets = self.limits.clip(np.asarray(hold, float))
            return {"event": "stop", "t": t}
        if kind == "go":
            was = self.stopped
            self.stopped = False
            return {"event": "go", "t": t} if was else None
        if kind == "mode":
            if command.value not in MODE_JOINTS or command.value == self.mode:
                return None
            old, self.mode = self.mode, str(command.value)
            self._pending_h, self._veto = 0.0, None
            if self.nudge_reset_on_mode:
                self._reset_steps()
            self._runs.clear()
            return {"event": "mode", "t": t, "from": old, "to": self.mode}
        if self.stopped:
            return {"event": "ignored", "t": t, "word": command.word, "why": "stopped"}
        if kind == "pose":
            if command.value not in POSES:
                return None
            new = self._targets.copy()
            new[2:] = pose_angles(str(command.value), self.limits)
            before, self._targets = self._targets, self.limits.clip(new)
            self.travel.pose(before, self._targets)
            if self.nudge_halving and self.nudge_reset_on_pose:
                self._reset_steps()  # a new sub-task: start coarse again
            return {"event": "pose", "t": t, "pose": command.value}
        if kind == "nudge":
            value = float(command.value)
            step = self._nudge_step(value, t)
            # H is counted in units of K_h, so the law's K_h * H moves the joint by `step`
            h = value * (step / self.kh) if self.nudge_halving and self.kh > 0 else command.value
            self._pending_h += float(h)
            self.nudge_log.append([t, self.mode, int(np.sign(value)), step])
            # "value": what this nudge adds to H (what brave_sim.study replays), "step": its rad
            return {"event": "nudge", "t": t, "value": h, "step": round(step, 6)}
        if kind in ("confirm", "reject"):
            return self._judge(kind == "confirm", t, t - command.latency_s - self.word_s - self.reaction_s)
        return None

    def _judge(self, accepted: bool, t: float, said_at: float) -> dict | None:
        """Confirm or reject the action the user was looking at when it started speaking."""
        judged = [run for run in self._runs if run["start"] <= said_at + 1e-9]
        run = judged[-1] if judged else (self._runs[-1] if self._runs else None)
        if run is None:
            return None
        label = run["label"]
        self.corrections.append(Correction(t, self.mode, label, accepted))
        undone, undone_t = 0, []
        if not accepted:
            window = self.reject_window_s
            steps = [(d, i) for when, d, i in run["steps"] if window is None or when >= t - window]
            undone = len(steps)
            undone_t = [round(self.outcomes[i][0], 6) for _, i in steps]
            if steps:
                self._targets = self.limits.clip(self._targets - np.sum([d for d, _ in steps], axis=0))
                for d, i in steps:
                    self.outcomes[i][2] = 0
                    self.outcomes[i][4] = True
                    self.travel.cancel(d)
            self._veto = label
            self._runs.remove(run)
        else:
            self._veto = None
        return {"event": "correction", "t": t, "mode": self.mode, "decoded": label,
                "accepted": accepted, "undone_steps": undone,
                # the decisions whose steps were cancelled (what brave_sim.study replays)
                "undone_t": undone_t}

    def nudge_step(self, joint: int) -> float:
        """The voice step (rad) a nudge of `joint` would take now, before any reversal."""
        return float(self._step[joint])

    def _reset_steps(self, joints=None) -> None:
        idx = slice(None) if joints is None else list(joints)
        self._step[idx] = self.kh
        self._last_sign[idx] = 0
        self._same_way[idx] = 0

    def _nudge_step(self, value: float, t: float) -> float:
        """The step of this nudge: K_h, or with halving the active joints' bisection step."""
        if not self.nudge_halving:
            return self.kh
        joints = list(self.active_joints)
        sign = int(np.sign(value))
        for j in joints:
            if self.nudge_reset_s is not None and t - self._last_nudge_t[j] > self.nudge_reset_s:
                self._reset_steps([j])  # a long pause: a new target, start coarse again
            if sign and self._last_sign[j] and sign != self._last_sign[j]:
                self._step[j] = max(self._step[j] / 2.0, self.nudge_min * self.kh)
                self._same_way[j] = 0
            if sign:
                self._same_way[j] += 1
                if self._same_way[j] >= 3 and self.nudge_growth > 1:
                    self._step[j] = min(self._step[j] * self.nudge_growth, self.kh)
                self._last_sign[j] = sign
            self._last_nudge_t[j] = t
        return float(np.max(self._step[joints]))

    # ------------------------------------------------------------ decisions
    def step(self, decision: Decision | None) -> np.ndarray:
        """Apply the law once (one decision period); returns the new targets."""
        t = decision.t if decision is not None else 0.0
        label = decision.label if decision is not None else "idle"
        if self.stopped:
            self._pending_h = 0.0
            self.outcomes.append([t, label, 0, 0.0, decision is not None and decision.action != 0])
            return self.targets
        action = 0
        if decision is not None:
            if self._veto is not None and label != self._veto:
                self._veto = None
            if label != self._veto:
                # a continuous design (control.design = "velocity") gives a float speed
                action = (decision.action if isinstance(decision.action, float)
                          else int(decision.action))
        vetoed = action == 0 and decision is not None and decision.action != 0
        self.outcomes.append([t, label, action, self._pending_h, vetoed])
        before = self._targets
        self._targets = hitl_update(before, action, self._pending_h, self.ka, self.kh,
                                    self.active_joints, self.limits)
        with_action_only = (hitl_update(before, action, 0.0, self.ka, 0.0, self.active_joints,
                                        self.limits) if action != 0 else before)
        self.travel.step(before, with_action_only, self._targets)
        if action != 0:
            last = self._runs[-1] if self._runs else None
            if last is None or last["label"] != label or t - last["last"] > self.run_gap_s + 1e-9:
                last = {"label": label, "start": t, "last": t, "steps": []}  # a new action
                self._runs.append(last)
            last["last"] = t
            last["steps"].append((t, with_action_only - before, len(self.outcomes) - 1))
        self._pending_h = 0.0
        return self.targets

    def sync(self, positions: np.ndarray) -> None:
        """Set the targets to where the arm is (e.g. after a fault or a reset)."""
        self._targets = self.limits.clip(np.asarray(positions, float))
