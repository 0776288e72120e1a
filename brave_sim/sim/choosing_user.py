"""A MODEL of a user (not a person) choosing a goal under shared autonomy (control.design = "goal_select").

What a person does in such a design (Xu et al. 2022; Downey et al. 2016), reduced to rules: it
knows which cup it wants, looks at it, and while the twin asks for a side it imagines the side
of the half that holds its cup (left: the larger-yaw half, brave_sim.control.goal_selection).
When a cup is proposed it says the confirm word ("go" or "yes") if it is its own, else "no",
and it says "no" whenever it sees the arm reaching for another one. With K_a = 0 (voice alone)
it cannot choose by imagery, so it says the confirm word to ask the twin for its default. It sees
the screen `reaction_delay_s` late, says one word at a time (each takes the voice channel's
time) and repeats a word no one answered after `patience_s`. "go" resumes a stop it did not ask for.

With fine adjustment (`bearing`: its cup's true bearing, given when control.fine_adjust is on),
it aims before it confirms: once its own cup is proposed it waits until it has seen the base come
to rest (|base speed| < STILL_RAD_S for `dwell_s`); then, while the hand's bearing (the base
angle it sees) is off the cup's by more than `tolerance_rad`, it imagines the side that turns
the base toward the cup (left toward the larger yaw, YAW_OF_SIDE, as the design reads it) for
as long as the error takes at the speed it learnt in calibration (`drive_speed_rad_s`, K_a x
the decision rate), then idles, waits `decoder_lag_s` + `reaction_delay_s` for the result and
looks again once the base is at rest; it holds the confirm word until the hand is aligned, then
confirms. While the autonomy reaches it keeps adjusting the same way. It sees the bearing
exactly (no perception noise).
"""
from __future__ import annotations

from collections import deque

import numpy as np

from brave_sim.control.goal_selection import YAW_OF_SIDE, split

NAME = "simulated choosing user (model)"
#: the base counts as at rest (the autonomy's turn done) below this speed (rad/s)
STILL_RAD_S = 0.05


class ChoosingUser:
    """Picks its goal among the design's candidates by imagery, confirms or undoes by voice."""

    name = NAME

    def __init__(self, target: int, design, voice, settings, imagines: bool = True,
                 bearing: float | None = None):
        self.target, self.design, self.voice, self.s = int(target), design, voice, settings
        self.bearing = None if bearing is None else float(bearing)
        self._arm: tuple[float, float] | None = None  # the base angle and speed seen
        self._settled = False  # the base seen at rest (dwell_s) since its cup was proposed
        self._still_since: float | None = None
        self._pulse: tuple[str, float] | None = None  # the side imagined, and until when
        self._look_from = 0.0  # after a pulse: when its result can be seen
        self.imagines = bool(imagines)
        self.intent = "idle"
        self.done = False
        self.events: list[dict] = []
        self._seen: deque[tuple[float, dict]] = deque()
        self._busy_until = 0.0
        self._last_word: tuple[str, float] | None = None

    @property
    def phase(self) -> str:
        return self._view["phase"] if self._view is not None else "selecting"

    _view: dict | None = None

    def observe(self, obs) -> None:
        """What the screen shows now (the design's display), seen reaction_delay_s later."""
        positions, velocities = getattr(obs, "positions", None), getattr(obs, "velocities", None)
        arm = None
        if self.bearing is not None and positions is not None:
            arm = (float(positions[0]), abs(float(velocities[0])) if velocities is not None else 0.0)
        self._seen.append((obs.t, dict(self.design.display), arm))

    def _perceive(self, t: float) -> dict | None:
        late = t - self.s.reaction_delay_s + 1e-9
        while len(self._seen) > 1 and self._seen[1][0] <= late:
            self._seen.popleft()
        if self._seen and self._seen[0][0] <= late:
            self._view, self._arm = self._seen[0][1], self._seen[0][2]
        return self._view

    def _say(self, word: str, t: float) -> None:
        if t < self._busy_until:
            return
        if self._last_word and self._last_word[0] == word and t - self._last_word[1] < self.s.patience_s:
            return  # give the last word time to be heard
        done = self.voice.say(word, t)
        self._busy_until = (t + self.s.word_s if done is None else done) + self.s.word_gap_s
        self._last_word = (word, t)
        self.events.append({"event": "user_says", "t": t, "word": word, "phase": self.phase})

    def act(self, t: float) -> str:
        """The intent imagined from now on (and any word said)."""
        view = self._perceive(t)
        self.intent = "idle"
        if view is None:
            return self.intent
        if view["stopped"]:
            self._say("go", t)
            return self.intent
        phase, chosen = view["phase"], view["chosen"]
        if phase == "selecting":
            if self.imagines:
                left, _ = split(tuple(view["in_play"]))
                self.intent = "left" if self.target in left else "right"
            else:
                self._say(self.s.confirm_word, t)
        elif chosen != self.target:
            self._say("no", t)
        elif self.bearing is not None and phase in ("proposed", "reach"):
            if self._aim(t) and phase == "proposed":
                self._say(self.s.confirm_word, t)
        elif phase == "proposed":
            self._say(self.s.confirm_word, t)
        elif phase == "lift":
            self.done = True
        if phase not in ("proposed", "reach") or chosen != self.target:
            self._settled, self._still_since, self._pulse = False, None, None
        return self.intent

    def _aim(self, t: float) -> bool:
        """Fine adjustment: imagine the side toward the cup while the hand is off it; True once
        the hand is seen aligned (after the base came to rest)."""
        if self._pulse is not None:
            side, until = self._pulse
            if t < until - 1e-9:
                self.intent = side
                return False
            self._pulse, self._settled, self._still_since = None, False, None
            self._look_from = t + self.s.decoder_lag_s + self.s.reaction_delay_s
        if self._arm is None or t < self._look_from - 1e-9:
            return False
        base, speed = self._arm
        if speed >= STILL_RAD_S:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = t
        self._settled = self._settled or (self._still_since is not None
                                          and t - self._still_since >= self.s.dwell_s - 1e-9)
        if not self._settled:
            return False
        error = self.bearing - base
        if abs(error) <= self.s.tolerance_rad:
            return True
        self.intent = next(side for side, sign in YAW_OF_SIDE.items() if sign * error > 0)
        self._pulse = (self.intent, t + abs(error) / max(self.s.drive_speed_rad_s, 1e-9))
        return False
