"""A MODEL of a user (not a person): plans a grasp, holds an intent, speaks, corrects.

It closes the loop in simulation. It sees the arm with a reaction delay and perception noise,
holds one intent at a time (left / right / idle for the active joint), says one word per
utterance through a voice channel (words take time), nudges when near the target or past
it, says "no" as soon as it sees the decoder move the arm the wrong way (the paper's
Algorithm 1: `reject_after` wrong decisions among the last `reject_memory` it perceived, after
its reaction delay) and "go" after a stop it did not ask for. A movement is imagined for the
planned travel time, and at least `min_imagery_s` (what the user learns in calibration: a
decoder with a 1.2 s window needs about that much imagery before it follows; it still lets go
when it sees the joint past the target). Seeded RNG: a seed gives the same user.

The "trained user" settings (all off by default; docs/study.md) make the same model play the
HITL law as a practised user would, within the same limits: the grip pose by voice in any mode,
the nudge words the recogniser hears best, fine travel by imagery, coarse travel by voice where
the decoder is unreliable, fixing a drifted joint right after a switch, re-grasping an empty
hand. With K_a = 0 (imagery moves nothing) it does not imagine and does not reject.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from brave_sim.config.user import UserConfig
from brave_sim.config.voice import SimulatedVoice

NAME = "simulated user (model)"

#: The grasp as the user plans it: (phase, mode, plan key), in order.
PHASES: tuple[tuple[str, str, str], ...] = (
    ("turn", "base", "base"),
    ("reach", "elbow", "elbow_reach"),
    ("grasp", "fingers", "fingers_closed"),
    ("lift", "elbow", "elbow_lift"),
)
_JOINT_OF_MODE = {"base": 0, "elbow": 1}
_FINGERS = ("thumb", "index", "middle", "ring", "little")
#: a nudge, once heard, is applied at the next decision and the servo takes ~0.45 s to move a
#: step of 0.25 rad on the twin (ruckig + the MG996R model): when the user may judge it landed
NUDGE_SETTLE_S = 0.5
#: the nudge words a vocabulary without directions (voice.directions = false) lacks
DIRECTION_WORDS = frozenset({"up", "down", "left", "right"})
#: fingers closed this far on average (rad) before the grasp: the hand is in the way, open it
HAND_CLOSED_RAD = 0.3


def _as_array(value) -> np.ndarray:
    """Plan entries are angles, arrays, or {finger: angle} dicts (taken in finger order)."""
    if isinstance(value, dict):
        return np.array([float(value[f]) for f in _FINGERS if f in value])
    return np.asarray(value, float)


@dataclass(frozen=True)
class Observation:
    """What the user can see at time t: the arm, the mode display, the last decoded label."""

    t: float
    positions: np.ndarray
    mode: str
    stopped: bool
    grasped: bool = False
    decoded: str = "idle"
    velocities: np.ndarray | None = None


class UserSettings(UserConfig):
    """The scenario's [user] section (`UserConfig`: its keys and defaults) plus what the loop
    knows of the arm and the voice, set from the scenario's other sections (parts.make_user)."""

    #: as the scenario's, but 0 is a setting of the model (the same word again at once) that a
    #: scenario file does not take
    patience_s: float = Field(UserConfig.model_fields["patience_s"].default, ge=0, le=30)
    #: how fast the user expects a held intent to move the joint (rad/s): K_a x decision rate,
    #: what a user learns in calibration
    drive_speed_rad_s: float = 0.45
    #: K_h as the user knows it from calibration (rad per nudge)
    nudge_step_rad: float = 0.0
    #: the step changes (the controller's step halving): judge it from what the arm shows, i.e.
    #: use the travel last SEEN after a lone nudge of that joint (K_h until one is seen), never
    #: the controller's state; set with control.nudge_halving
    step_from_arm: bool = False
    #: the wearer's vocabulary holds the nudge words (voice.directions); without them the user
    #: never says one
    directions: bool = True
    #: how long a word takes to say, when the voice channel does not tell (voice.word_s, and
    #: that key's default)
    word_s: float = SimulatedVoice.model_fields["word_s"].default


class SimulatedUser:
    """Model of a user working through PHASES with EEG intent and voice words."""

    name = NAME

    def __init__(self, plan: dict, voice, settings: UserSettings | None = None,
                 rng: np.random.Generator | None = None):
        self.plan = {k: _as_array(v) for k, v in plan.items()}
        self.voice = voice
        self.s = settings or UserSettings()
        self.rng = rng or np.random.default_rng(0)
        self.phase_index = 0
        self.intent = "idle"
        self.done = False
        self._seen: deque[Observation] = deque()
        self._busy_until = 0.0
        self._last_word: tuple[str, float] | None = None
        self._decoded: deque[tuple[str, str]] = deque(maxlen=self.s.reject_memory)
        self._last_seen_t = -1.0
        self._run_label, self._run_start = "idle", 0.0
        self._grasp_seen_at: float | None = None
        self._within_since: float | None = None
        self._settle_until = 0.0
        self._pulse_until = 0.0
        self._intent_history: deque[tuple[float, str]] = deque(maxlen=256)
        #: nudges said but not yet seen landing: (time the user expects to see it, sign)
        self._in_flight: list[tuple[float, int]] = []
        self._switched_to: str | None = None
        self._empty_since: float | None = None
        self.events: list[dict] = []
        #: step_from_arm: per mode, the travel last seen after a lone nudge (rad); the nudge
        #: being watched (mode, position seen when said, when it should be seen landed); when
        #: the last nudge should be seen landed
        self._step_seen: dict[str, float] = {}
        self._watch: tuple[str, float, float] | None = None
        self._last_nudge_land = -np.inf
        #: accept_after_landing / nudge_after_landing: when the last nudge said can be seen landed
        self._nudge_seen_landed = -np.inf
        self._obs: Observation | None = None
        #: imagery_tries: the burst under way (target key, when it began) and, per target, the
        #: |error| imagery is measured against and the imagery time spent since it last helped
        self._burst: tuple[str, float] | None = None
        self._imagery_from: dict[str, float] = {}
        self._imagery_spent: dict[str, float] = {}

    @property
    def phase(self) -> str:
        return "hold" if self.done else PHASES[self.phase_index][0]

    # ------------------------------------------------------------ perception
    def observe(self, obs: Observation) -> None:
        """Queue what the arm shows now; the user acts on it after the reaction delay."""
        self._seen.append(obs)

    def _perceive(self, t: float) -> Observation | None:
        latest = None
        while self._seen and self._seen[0].t <= t - self.s.reaction_delay_s:
            latest = self._seen.popleft()
            if latest.t > self._last_seen_t:
                if latest.decoded != self._run_label:  # a new decoded action starts here
                    self._run_label, self._run_start = latest.decoded, latest.t
                # an action is judged by what the user wanted when it began (lag allowed for):
                # the tail of a right movement that runs on after the user let go is not wrong
                wanted = self._intents_between(self._run_start - self.s.decoder_lag_s,
                                               self._run_start)
                self._decoded.append((latest.decoded, wanted))
                self._last_seen_t = latest.t
        if latest is None:
            return None
        noisy = latest.positions + self.rng.normal(0.0, self.s.perception_noise_rad,
                                                   latest.positions.shape)
        return Observation(latest.t, noisy, latest.mode, latest.stopped, latest.grasped,
                           latest.decoded)

    def _intents_between(self, start: float, end: float) -> frozenset:
        """Every intent held at some time in [start, end]."""
        held = {self._intent_at(start)}
        held.update(value for since, value in self._intent_history if start < since <= end)
        return frozenset(held)

    def _intent_at(self, t: float) -> str:
        label = "idle"
        for since, value in self._intent_history:
            if since > t:
                break
            label = value
        return label

    # ------------------------------------------------------------ speaking
    def _say(self, word: str, t: float, repeat: bool = False) -> bool:
        """Say one word (one per utterance); `repeat`: a planned series (coarse nudges) that
        need not wait `patience_s` before the same word again."""
        if t < self._busy_until:
            return False
        if not self.s.directions and word in DIRECTION_WORDS:
            return False  # not in this wearer's vocabulary (voice.directions = false)
        if (not repeat and self._last_word and self._last_word[0] == word
                and t - self._last_word[1] < self.s.patience_s):
            return False  # give the last word time to be heard
        done = self.voice.say(word, t)
        if done is None:  # a channel that does not report when the word ends
            done = t + self.s.word_s
        self._busy_until = done + self.s.word_gap_s
        self._settle_until = done + self.s.expect_latency_s + self.s.reaction_delay_s
        self._last_word = (word, t)
        self.events.append({"event": "user_says", "t": t, "word": word, "phase": self.phase})
        if self.s.step_from_arm and word in (self.s.nudge_plus, self.s.nudge_minus):
            self._watch_nudge(t, done)
        if ((self.s.accept_after_landing or self.s.nudge_after_landing)
                and word in (self.s.nudge_plus, self.s.nudge_minus)):
            self._nudge_seen_landed = (done + self.s.expect_latency_s + NUDGE_SETTLE_S
                                       + self.s.reaction_delay_s)
        return True

    # ------------------------------------------------------------ the step, as seen
    @staticmethod
    def _joint_value(obs: Observation, mode: str) -> float:
        if mode == "fingers":
            return float(np.mean(obs.positions[2:]))
        return float(obs.positions[_JOINT_OF_MODE[mode]])

    def _watch_nudge(self, t: float, done: float) -> None:
        """Watch a nudge's travel, only if the arm seen now has finished the last nudge (a
        nudge said while another one moves would mix the two)."""
        obs = self._obs
        land = done + self.s.expect_latency_s + NUDGE_SETTLE_S
        lone = obs is not None and obs.t >= self._last_nudge_land and self._watch is None
        self._watch = (obs.mode, self._joint_value(obs, obs.mode), land) if lone else None
        self._last_nudge_land = max(self._last_nudge_land, land)

    def _see_step(self, obs: Observation) -> None:
        """Once a watched nudge should have landed, take the travel seen as the step (a nudge
        not heard moves nothing, and teaches nothing)."""
        if self._watch is None or obs.t < self._watch[2]:
            return
        mode, before, _ = self._watch
        self._watch = None
        travel = abs(self._joint_value(obs, mode) - before)
        if travel > 0.25 * self.s.tolerance_rad:
            self._step_seen[mode] = travel

    def _nudge_step(self) -> float:
        """The step a nudge takes as this user knows it: K_h (calibration) or, with
        `step_from_arm`, the step it last saw the active joint take."""
        if not self.s.step_from_arm or self._obs is None:
            return self.s.nudge_step_rad
        return self._step_seen.get(self._obs.mode, self.s.nudge_step_rad)

    # ------------------------------------------------------------ acting
    def _error(self, obs: Observation, mode: str, key: str) -> float:
        target = self.plan[key]
        if mode == "fingers":
            return float(np.mean(target) - np.mean(obs.positions[2:]))
        return float(target - obs.positions[_JOINT_OF_MODE[mode]])

    def _advance_phase(self, t: float, obs: Observation) -> None:
        self.events.append({"event": "user_phase_done", "t": t, "phase": self.phase})
        self.phase_index += 1
        if self.phase_index < len(PHASES) and PHASES[self.phase_index][0] == "grasp":
            # before closing the hand, look again: has the base or elbow drifted off since?
            for k, (name, mode, key) in enumerate(PHASES[:self.phase_index]):
                if abs(self._error(obs, mode, key)) > self.s.recheck_factor * self.s.tolerance_rad:
                    self.events.append({"event": "user_goes_back", "t": t, "phase": name})
                    self.phase_index = k
                    break
        self._decoded.clear()
        self._within_since = None
        if self.phase_index >= len(PHASES):
            self.done = True

    def act(self, t: float) -> str:
        """Update intent (and maybe speak) at time t; returns the intent label."""
        intent = self._act(t)
        if not self._intent_history or self._intent_history[-1][1] != intent:
            self._intent_history.append((t, intent))
        return intent

    def _act(self, t: float) -> str:
        obs = self._perceive(t)
        if obs is None:
            return self.intent
        self._obs = obs
        if self.s.step_from_arm:
            self._see_step(obs)
        if self.s.regrasp and self._lost_the_object(t, obs):
            return self.intent
        if self.done:
            self.intent = "idle"
            return self.intent
        name, mode, key = PHASES[self.phase_index]
        if name == "grasp" and self.s.use_poses and self.s.pose_without_mode:
            mode = obs.mode  # "grip" acts in any mode: no switch to fingers and back
        if obs.stopped:
            self.intent = "idle"
            self._say("go", t)
            return self.intent
        if (self.s.regrasp and name in ("turn", "reach")
                and float(np.mean(obs.positions[2:])) > HAND_CLOSED_RAD):
            # the hand closed before the grasp (a word heard as "grip"): open it first
            self.intent = "idle"
            if t >= self._settle_until:
                self._say("open", t)
            return self.intent
        if obs.mode != mode:
            self.intent = "idle"
            if t >= self._settle_until:  # wait to see whether the last word switched it
                self._say(mode, t)
            return self.intent
        if self.s.recheck_on_switch and self._switched_to != obs.mode:
            self._switched_to = obs.mode
            if self._look_back(t, obs):
                return self.intent
        holding_reach = False
        if name == "grasp" and self.s.use_poses and self.s.pose_without_mode:
            reach_error = self._error(obs, "elbow", "elbow_reach") if obs.mode == "elbow" else 0.0
            if not obs.grasped and abs(reach_error) > self.s.tolerance_rad:
                # the elbow is still active: keep it at the reach (imagery) before gripping
                key, mode, holding_reach = "elbow_reach", "elbow", True
            else:
                key, mode = "fingers_closed", "fingers"
        error = self._error(obs, mode, key)
        if name == "grasp" and obs.grasped:
            if self._grasp_seen_at is None:
                self._grasp_seen_at = t
            if t - self._grasp_seen_at < self.s.squeeze_s and not self.s.use_poses:
                self.intent = "right"  # squeeze: keep closing a moment after contact
                return self.intent
        within = abs(error) <= self.s.tolerance_rad or (name == "grasp" and obs.grasped)
        if within:
            self.intent = "idle"
            if self._within_since is None:
                self._within_since = t
            self._end_burst(t, key, error)
            landed = not self.s.accept_after_landing or t >= self._nudge_seen_landed
            if t - self._within_since >= self.s.dwell_s and t >= self._settle_until and landed:
                self._advance_phase(t, obs)
                return self.intent
            return self._maybe_reject(t)  # a stray movement off the target is rejected too
        self._within_since = None
        if t < self._nudge_wait_until() and abs(error) <= self.s.nudge_zone_rad:
            self.intent = "idle"  # a nudge is on its way: wait to see it land
            return self._maybe_reject(t)
        if name == "grasp" and self.s.use_poses and not holding_reach:
            self.intent = "idle"
            if t >= self._settle_until:
                self._say("grip", t)
            return self.intent
        if self.s.coarse_by_voice and self._coarse_nudge(t, error):
            return self._maybe_reject(t)
        if self.s.drive_speed_rad_s <= 0:  # imagery moves nothing (K_a = 0): voice alone
            self.intent = "idle"
            if t >= self._nudge_wait_until():
                self._say(self._nudge_word(error), t)
            return self.intent
        direction = "right" if error > 0 else "left"
        moving = {"right": 1.0, "left": -1.0}.get(self.intent, 0.0)
        if moving:
            # a planned (ballistic) movement: hold the intent for the planned time, cut it
            # short only when the joint is seen past the target
            if t < self._pulse_until and moving * error > 0:
                return self._maybe_reject(t)
            self._end_burst(t, key, error)
            self.intent = "idle"
            self._settle_until = max(self._settle_until, t + self.s.reaction_delay_s
                                     + self.s.decoder_lag_s)
        elif t < self._settle_until:
            self.intent = "idle"  # let the last movement or word land before judging it
        elif ((abs(error) > self.s.nudge_zone_rad or self.s.fine_by_imagery)
              and not self._imagery_given_up(key)):
            # plan a movement that covers most of the error at the speed K_a gives
            self.intent = direction
            self._start_burst(t, key, error)
            duration = (abs(error) - 0.5 * self.s.tolerance_rad) / max(self.s.drive_speed_rad_s, 1e-6)
            duration = max(0.0, duration - self.s.anticipate_s)
            # a decoder that needs a whole window of imagery sees nothing in a shorter burst
            self._pulse_until = t + max(duration, self.s.min_imagery_s)
        else:
            self.intent = "idle"
            self._say(self._nudge_word(error), t)
        return self._maybe_reject(t)

    def _start_burst(self, t: float, key: str, error: float) -> None:
        if self._burst is not None:  # one that ended in another branch
            self._end_burst(t, self._burst[0], error)
        self._imagery_from.setdefault(key, abs(error))
        self._burst = (key, t)

    def _end_burst(self, t: float, key: str, error: float) -> None:
        """A burst of imagery ends (run out, cut short, or the joint seen on target): add its
        time to the target's imagery spent, unless the joint came a tolerance closer than where
        imagery started (then count again from here; less than that can be perception noise)."""
        if self._burst is None:
            return
        burst_key, started = self._burst
        self._burst = None
        if burst_key != key:
            return
        if abs(error) < self._imagery_from[key] - self.s.tolerance_rad:
            self._imagery_from[key], self._imagery_spent[key] = abs(error), 0.0
            return
        was_given_up = self._imagery_given_up(key)
        self._imagery_spent[key] = self._imagery_spent.get(key, 0.0) + (t - started)
        if self._imagery_given_up(key) and not was_given_up:
            self.events.append({"event": "user_imagery_given_up", "t": t, "target": key})

    def _imagery_given_up(self, key: str) -> bool:
        budget = self.s.imagery_tries * max(self.s.min_imagery_s, 1.0)
        return self.s.imagery_tries > 0 and self._imagery_spent.get(key, 0.0) >= budget - 1e-9

    def _nudge_wait_until(self) -> float:
        """Until when a fine nudge waits: the last word's expected effect, and with
        `nudge_after_landing` also the last nudge's step seen landed (its own words' timing and
        the servo's step time, nothing the controller reports)."""
        if self.s.nudge_after_landing:
            return max(self._settle_until, self._nudge_seen_landed)
        return self._settle_until

    def _nudge_word(self, towards: float) -> str:
        """The nudge word that moves the active joint the way of `towards` (> 0: plus)."""
        return self.s.nudge_plus if towards > 0 else self.s.nudge_minus

    def _lost_the_object(self, t: float, obs: Observation) -> bool:
        """Lifting (or holding) with an empty hand for `regrasp_after_s`: open the hand and go
        back to the reach (a grip that closed too high or too low, an object that slipped)."""
        lifting = self.done or PHASES[self.phase_index][0] == "lift"
        if not lifting or obs.grasped:
            self._empty_since = None
            return False
        if self._empty_since is None:
            self._empty_since = obs.t
        if obs.t - self._empty_since < self.s.regrasp_after_s:
            return False
        self.intent = "idle"
        if self._say("open", t):
            self.events.append({"event": "user_goes_back", "t": t, "phase": "reach"})
            self.done, self.phase_index = False, 1
            self._grasp_seen_at, self._within_since, self._empty_since = None, None, None
            self._decoded.clear()
        return True

    def _coarse_nudge(self, t: float, error: float) -> bool:
        """Coarse travel by voice: say a nudge while what is left to travel is at least
        `coarse_fraction` of a step of K_h (so a nudge overshoots by at most the rest of a step;
        imagery finishes), one at a time unless `pipeline_nudges`.
        True when the user is busy with nudges (imagery rests meanwhile)."""
        step = self._nudge_step()
        # a nudge that had landed by the moment the user now sees is in the positions it sees
        seen_t = t - self.s.reaction_delay_s
        self._in_flight = [(land, sign) for land, sign in self._in_flight if land > seen_t]
        if step <= 0:
            return False
        if self._in_flight:
            # another nudge before the last ones are seen only the same way and with a whole
            # step still to go after them: a position seen mid-way can make the user count a
            # landed nudge twice, which then only undershoots
            flying = sum(sign for _, sign in self._in_flight)
            remaining = error - step * flying
            if not self.s.pipeline_nudges or remaining * flying <= 0 or abs(remaining) < step:
                return True  # wait to see them land (or not: 1 in 5 words is not heard)
        remaining = error - step * sum(sign for _, sign in self._in_flight)
        if abs(remaining) < self.s.coarse_fraction * step:
            return False
        self.intent = "idle"
        sign = 1 if remaining > 0 else -1
        if self._say(self._nudge_word(sign), t, repeat=True):
            # lands once heard, applied at the next decision and moved by the servo (~0.5 s for
            # a step, measured on the twin)
            self._in_flight.append((self._busy_until - self.s.word_gap_s + self.s.expect_latency_s
                                    + NUDGE_SETTLE_S, sign))
        return True

    def _look_back(self, t: float, obs: Observation) -> bool:
        """After a switch: if a joint placed earlier drifted off, go back to it now."""
        for k, (name, mode, key) in enumerate(PHASES[:self.phase_index]):
            if mode == "fingers":
                continue
            if abs(self._error(obs, mode, key)) > self.s.recheck_factor * self.s.tolerance_rad:
                self.events.append({"event": "user_goes_back", "t": t, "phase": name})
                self.phase_index = k
                self._decoded.clear()
                self._within_since = None
                self.intent = "idle"
                return True
        return False

    def _maybe_reject(self, t: float) -> str:
        # with K_a = 0 a decoded action moves nothing: nothing to reject
        if self.s.reject_wrong and self.s.drive_speed_rad_s > 0 and self._decoder_keeps_failing():
            if self._say("no", t):
                self._decoded.clear()
        return self.intent

    def _decoder_keeps_failing(self) -> bool:
        """Algorithm 1's trigger: recent decoded actions go against the way the user wants.

        A decoded movement is wrong when the user held no such intent in the `decoder_lag_s`
        before the decoded action began (the opposite direction, or a movement that started
        while it wanted the joint to rest); a decoder that lags the user's switch is slow, not
        wrong. It counts the decisions of the latest wrong label, the action a "no" cancels. Only the last `reject_memory` decisions count.
        """
        moving = ("left", "right")
        recent = [decoded for decoded, wanted in list(self._decoded)[-self.s.reject_memory:]
                  if decoded in moving and decoded not in wanted]
        return bool(recent) and recent.count(recent[-1]) >= self.s.reject_after
