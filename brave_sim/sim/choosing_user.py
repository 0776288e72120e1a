"""A MODEL of a user (not a person) choosing a goal under shared autonomy (control.design = "goal_select").

What a person does in such a design (Xu et al. 2022; Downey et al. 2016), reduced to rules: it
knows which cup it wants, looks at it, and while the twin asks for a side it imagines the side
of the half that holds its cup (left: the larger-yaw half, brave_sim.control.goal_selection).
When a cup is proposed it says the confirm word ("go" or "yes") if it is its own, else "no",
and it says "no" whenever it sees the arm reaching for another one. With K_a = 0 (voice alone)
it cannot choose by imagery, so it says the confirm word to ask the twin for its default. It sees
the screen `reaction_delay_s` late, says one word at a time (each takes the voice channel's
time) and repeats a word no one answered after `patience_s`. "go" resumes a stop it did not ask for.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from brave_sim.control.goal_selection import split

NAME = "simulated choosing user (model)"


class ChoosingUser:
    """Picks its goal among the design's candidates by imagery, confirms or undoes by voice."""

    name = NAME

    def __init__(self, target: int, design, voice, settings, imagines: bool = True):
        self.target, self.design, self.voice, self.s = int(target), design, voice, settings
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
        self._seen.append((obs.t, dict(self.design.display)))

    def _perceive(self, t: float) -> dict | None:
        late = t - self.s.reaction_delay_s + 1e-9
        while len(self._seen) > 1 and self._seen[1][0] <= late:
            self._seen.popleft()
        if self._seen and self._seen[0][0] <= late:
            self._view = self._seen[0][1]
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
        elif phase == "proposed":
            self._say(self.s.confirm_word, t)
        elif phase == "lift":
            self.done = True
        return self.intent
