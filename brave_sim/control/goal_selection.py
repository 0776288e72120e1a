"""Shared autonomy (`control.design = "goal_select"`): the brain chooses the goal, the arm carries it out.

The twin knows the candidates on the table (where each stands, not which one is wanted). While
selecting, the decoder's left-vs-right evidence accumulates over its decisions as a sequential
probability ratio test, e += clip(log(p_left / p_right), ±clip), from `dead_s` after the set
changed; at |e| >= threshold the larger-yaw half of the set still in play (the user's left,
facing the way the arm does at home) or the other half is kept. Two candidates take one such
decision, four take two. The one left is proposed: the base turns toward it, hand high and open.
"go" or "yes" confirms and the autonomy reaches, grips and lifts (every target through ruckig,
as the HITL law's); "no" undoes (the hand opens and rises, the base stays, the whole set is in
play again with the evidence cleared). "stop" holds the arm; "go" after it resumes.

Voice alone (K_a = 0: imagery moves nothing): no evidence counts, and "go" while selecting
proposes the candidate nearest the hand's bearing; that is all voice can do here, by chance.

Fine adjustment (`fine_adjust`, off by default): the plans are the autonomy's, built on the
bearings it perceives (`control.vision_error_rad` models its error), so the hand may stand
beside the cup. While the candidate is proposed or reached for (phases FINE_PHASES, before the
grip closes) each decision moves the base target by the paper's law (brave_sim.control.hitl.
hitl_update, clipped to the joint ranges), offset += K_a * a(t) + K_h * H(t): a(t) is the side
as the selection reads it, YAW_OF_SIDE (left: +1, toward the larger yaw; right: -1; idle: 0),
the opposite of the continuous design's base sign, so one imagined side means one direction
in the whole design; H(t) = 0, the vocabulary has no direction words here (the wearer's
correction is the "no" that undoes the goal). Steps count from `dead_s` after the proposal
(the wearer sees it first, as the evidence). Every later stage (reach, close, lift) keeps the
offset; a new proposal starts it at 0.

The rule (threshold, and how evidence is weighted and leaks: e = (1 - leak) e + x, x times
1 - p_idle with weighting "not_idle") is the scenario's when it sets `selection_threshold`, else
the wearer's own from its bundle's calibration (manifest `selection.tradeoff`,
brave_sim.decode.selection.pick_rule): the most bits per minute whose false selections at rest
stayed within `selection_rest_budget` a minute.
"""
from __future__ import annotations

import numpy as np

from brave_sim.control.hitl import hitl_update
from brave_sim.control.travel import TravelLedger
from brave_sim.decode.selection import evidence_step, pick_rule
from brave_sim.errors import BraveError
from brave_sim.interfaces import Decision

#: the arm holds each autonomous stage this long after ruckig reached its target (s): the
#: servos lag the commanded trajectory; the grip needs the digits to squeeze
SETTLE_S = {"reach": 0.4, "close": 0.8}
#: how close the smoothed command must come to a stage's target (rad) to count as there
ARRIVED_RAD = 0.01
#: the phases in which fine adjustment moves the base (before the grip closes)
FINE_PHASES = ("proposed", "reach")
#: a(t) of fine adjustment: the side the wearer imagines, as the selection reads it (the
#: larger-yaw half is the left one, `split`), so left turns the base toward the larger yaw
YAW_OF_SIDE = {"left": +1, "right": -1}


def split(candidates: tuple[int, ...]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(left half, right half) of candidates in yaw order (the larger yaws are to the left;
    an odd middle one goes with the right half)."""
    half = len(candidates) // 2
    return tuple(candidates[len(candidates) - half:]), tuple(candidates[:len(candidates) - half])


def selection_rule_of(decoder, rest_budget: float, origin: str = "scenario") -> dict | None:
    """The wearer's rule (weighting, leak, threshold) from its bundle's calibration trade-off
    (manifest `selection.tradeoff`, brave_sim.decode.selection.pick_rule at `rest_budget`);
    None without a trade-off."""
    manifest = getattr(decoder, "manifest", None) or {}
    rows = (manifest.get("selection") or {}).get("tradeoff")
    if not rows:
        return None
    rows = [dict({"weighting": "none", "leak": 0.0}, **r) for r in rows]
    return pick_rule(rows, rest_budget)


class GoalSelect:
    """The selection, the proposal and the autonomous grasp of one episode.

    `plans[i]` is the grasp plan (brave_sim.sim.kinematics.grasp_plan) of candidate i, in yaw
    order; `plan_targets(plan, stage)` the stage's joint targets; `start` the arm's pose."""

    name = "goal_select"
    shapes_decisions = True
    #: a decision moves nothing (its â is 0): the accumulated evidence chooses, the autonomy moves
    moves_on_decisions = False

    def __init__(self, plans: list[dict], plan_targets, start: np.ndarray, threshold: float, *,
                 clip: float = 2.0, dead_s: float = 0.5, use_decoder: bool = True, events=None,
                 weighting: str = "none", leak: float = 0.0, fine_adjust: bool = False,
                 ka: float = 0.0, kh: float = 0.0, limits=None, vision_errors=None):
        if len(plans) < 2:
            raise BraveError("control.design = 'goal_select' needs task.candidates >= 2.")
        if not threshold > 0:
            raise BraveError("control.selection_threshold must be > 0.")
        self.plans, self._plan_targets = plans, plan_targets
        if weighting not in ("none", "not_idle") or not 0.0 <= leak < 1.0:
            raise BraveError("goal selection's evidence weighting is 'none' or 'not_idle', its leak in [0, 1).")
        self.threshold, self.clip, self.dead_s = float(threshold), float(clip), float(dead_s)
        self.weighting, self.leak = weighting, float(leak)
        self.use_decoder, self.events = bool(use_decoder), events
        self.fine_adjust, self.ka, self.kh, self.limits = bool(fine_adjust), float(ka), float(kh), limits
        if self.fine_adjust and limits is None:
            raise BraveError("goal selection's fine adjustment needs the arm's joint limits.")
        #: the perceived bearing minus the true one of each candidate (for the summary), or None
        self.vision_errors = None if vision_errors is None else [float(e) for e in vision_errors]
        #: the fine adjustment's base offset from the proposed plan's bearing (rad), and its steps
        self.offset = 0.0
        self.fine_steps = {"left": 0, "right": 0}
        self.targets = np.asarray(start, float).copy()
        self.phase = "selecting"  # selecting -> proposed -> reach -> close -> lift
        self.in_play: tuple[int, ...] = tuple(range(len(plans)))
        self.chosen: int | None = None
        self.stopped = False
        self.evidence = 0.0
        self._since = 0.0  # when the set in play last changed (evidence counts from dead_s on)
        self._stage_reached: float | None = None
        self._stage_name: str | None = None
        self._position: np.ndarray | None = None
        #: every binary choice the evidence made: [t started, t decided, set, side ("left"/"right")]
        self.choices: list[list] = []
        #: every proposal: [t its selection began, t, candidate, how ("brain" / "default"),
        #: outcome ("confirmed" / "undone" / None)]
        self.proposals: list[list] = []
        self.undone = 0
        self.evidence_decisions = 0
        self._began = 0.0  # when the selection now running began (the start, or the last "no")
        #: who moved the arm: the autonomy's target travel toward a goal the brain chose is the
        #: decoder's, toward the default pick the voice's; a "no" moves the brain's travel of
        #: the undone goal to decoder_cancelled_rad and its release counts for no one
        self.travel = TravelLedger()
        self._goal_travel = 0.0

    # ------------------------------------------------------------ what the user sees
    @property
    def display(self) -> dict:
        """What the screen shows the wearer: the phase, the candidates in play, the proposal."""
        return {"phase": self.phase, "in_play": self.in_play, "chosen": self.chosen, "stopped": self.stopped}

    # ------------------------------------------------------------ the decoder's evidence
    def shape(self, decision: Decision, t: float) -> Decision:
        """Accumulate the decision's evidence while selecting (with fine adjustment, step the
        base while approaching); the HITL law gets â = 0 (the autonomy moves the arm)."""
        if (self.fine_adjust and self.phase in FINE_PHASES and self.use_decoder and not self.stopped
                and t - self._since >= self.dead_s):  # from dead_s after the proposal, as the evidence
            self._fine_step(YAW_OF_SIDE.get(decision.label, 0))
        if self.phase == "selecting" and self.use_decoder and not self.stopped and t - self._since >= self.dead_s:
            p = decision.probabilities
            x = evidence_step(float(p.get("left", 0.0)), float(p.get("right", 0.0)), self.clip,
                              float(p.get("idle", 0.0)), self.weighting)
            self.evidence = (1.0 - self.leak) * self.evidence + x
            self.evidence_decisions += 1
            if abs(self.evidence) >= self.threshold:
                self._choose("left" if self.evidence > 0 else "right", t)
        label = "idle"
        return Decision(decision.t, label, 0, decision.confidence, decision.probabilities, decision.latency_s)

    def _fine_step(self, action: int) -> None:
        """One step of the paper's law on the base: K_a * a(t) + K_h * H(t), H(t) = 0."""
        if action == 0:
            return
        before = self.targets
        self.targets = before.copy()  # the base alone moves (and alone is clipped to its range)
        self.targets[0] = hitl_update(before, action, 0.0, self.ka, self.kh, (0,), self.limits)[0]
        self.offset = float(self.targets[0] - self.plans[self.chosen]["base"])
        self.fine_steps["left" if action > 0 else "right"] += 1
        self.travel.step(before, self.targets, self.targets)  # the decoder's (a brain-chosen goal)
        self._goal_travel += float(np.sum(np.abs(self.targets - before)))
        self._stage_reached = None  # the target moved: arrival is judged anew

    def _choose(self, side: str, t: float) -> None:
        left, right = split(self.in_play)
        kept = left if side == "left" else right
        self.choices.append([round(self._since, 6), round(t, 6), list(self.in_play), side])
        self._log(t, {"event": "goal_choice", "side": side, "in_play": list(self.in_play), "kept": list(kept)})
        self._new_set(kept, t)
        if len(kept) == 1:
            self._propose(kept[0], t, "brain")

    def _new_set(self, in_play: tuple[int, ...], t: float) -> None:
        self.in_play, self.evidence, self._since = tuple(in_play), 0.0, t

    def _propose(self, candidate: int, t: float, how: str) -> None:
        self.phase, self.chosen = "proposed", int(candidate)
        self._goal_travel, self.offset = 0.0, 0.0
        self.proposals.append([round(self._began, 6), round(t, 6), self.chosen, how, None])
        self._stage(t, "aim")
        self._log(t, {"event": "goal_proposed", "candidate": self.chosen, "how": how})

    # ------------------------------------------------------------ the wearer's words
    def hear(self, command, t: float) -> None:
        kind = command.kind
        if kind == "stop":  # hold where the command is now (the travel not made stays counted)
            self.stopped = True
            if self._position is not None:
                self.targets = self._position.copy()
            return
        if kind == "go" and self.stopped:  # resume the stage that was stopped
            self.stopped = False
            if self._stage_name is not None and self.phase != "selecting":
                self._stage(t, self._stage_name)
            return
        if self.stopped:
            return
        if kind in ("go", "confirm"):
            if self.phase == "proposed":
                self.proposals[-1][4] = "confirmed"
                self._log(t, {"event": "goal_confirmed", "candidate": self.chosen})
                self._stage(t, "reach")
            elif self.phase == "selecting" and not self.use_decoder:
                self._propose(self._nearest(), t, "default")
        elif kind == "reject" and self.phase != "selecting":
            self.undone += 1
            if self.proposals:
                self.proposals[-1][4] = "undone"
            self._log(t, {"event": "goal_undone", "candidate": self.chosen, "phase": self.phase})
            if self.proposals and self.proposals[-1][3] == "brain":
                self.travel.cancel(np.array([self._goal_travel]))
            self._goal_travel = 0.0
            released = self.targets.copy()
            released[1], released[2:] = 0.0, 0.0  # hand up and open where the base is
            self.targets, self.phase, self.chosen, self._stage_name = released, "selecting", None, None
            self._new_set(tuple(range(len(self.plans))), t)
            self._began = t

    def _nearest(self) -> int:
        bearing = float(self.targets[0])
        return int(np.argmin([abs(p["base"] - bearing) for p in self.plans]))

    # ------------------------------------------------------------ the autonomy
    def _stage(self, t: float, stage: str) -> None:
        self.phase = stage if stage != "aim" else "proposed"
        self._stage_name = stage
        before = self.targets
        self.targets = np.asarray(self._plan_targets(self.plans[self.chosen], stage), float)
        if self.fine_adjust:  # the bearing as adjusted, within the base's range
            adjusted = self.targets.copy()
            adjusted[0] += self.offset
            self.targets[0] = self.limits.clip(adjusted)[0]
        self._stage_reached = None
        if self.proposals and self.proposals[-1][3] == "brain":
            self.travel.step(before, self.targets, self.targets)
            self._goal_travel += float(np.sum(np.abs(self.targets - before)))
        else:
            self.travel.step(before, before, self.targets)

    def drive(self, t: float, position: np.ndarray) -> np.ndarray:
        """The targets now, given where ruckig's command is: a stage whose target the command
        reached (and has settled for SETTLE_S) hands over to the next."""
        self._position = np.asarray(position, float)
        if self.phase in ("reach", "close") and not self.stopped:
            if self._stage_reached is None and np.max(np.abs(position - self.targets)) <= ARRIVED_RAD:
                self._stage_reached = t
            if self._stage_reached is not None and t - self._stage_reached >= SETTLE_S[self.phase]:
                self._stage(t, "close" if self.phase == "reach" else "lift")
        return self.targets

    def _log(self, t: float, event: dict) -> None:
        if self.events is not None:
            self.events.log(dict(event, t=t))

    def open_selection_s(self, end_t: float) -> float:
        """Seconds the selection running at `end_t` has taken (0 unless selecting then)."""
        return max(0.0, end_t - self._began) if self.phase == "selecting" and self.use_decoder else 0.0

    def summary(self) -> dict:
        return {"selection_threshold": self.threshold, "selection_weighting": self.weighting,
                "selection_leak": self.leak, "evidence_clip": self.clip, "dead_s": self.dead_s,
                "candidates": len(self.plans), "choices": self.choices, "proposals": self.proposals,
                "undone": self.undone, "evidence_decisions": self.evidence_decisions,
                "final_phase": self.phase,
                **({"fine_adjust": {"offset_rad": round(self.offset, 6), "steps": dict(self.fine_steps),
                                    "ka": self.ka}} if self.fine_adjust else {}),
                **({"vision_error_rad": [round(e, 6) for e in self.vision_errors]}
                   if self.vision_errors is not None else {})}
