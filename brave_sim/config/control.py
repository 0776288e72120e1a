"""`[control]`: the HITL law's gains and voice steps, and the design that turns the decoder's
output into the law's a(t) (brave_sim/control/designs.py), one model per design:

- `DiscreteControl` ("discrete"): the 3-class label;
- `VoiceGatedControl` ("voice_gated"): left vs right while a voice word holds the gate open;
- `VelocityControl` ("velocity"): a continuous speed from p(right) - p(left);
- `GoalSelectControl` ("goal_select"): shared autonomy, the decoder's accumulated evidence
  chooses one of the task's candidates and the arm grasps it (brave_sim/control/goal_selection.py).
"""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field

from brave_sim.config._kinds import KindSection, Kinds


class _Control(KindSection):
    #: 0 = the decoder moves nothing (voice alone), for measuring the decoder's share
    ka: float = Field(0.03, ge=0, le=0.5)
    kh: float = Field(0.05, ge=0, le=0.5)
    decision_rate_hz: float = Field(15.0, ge=1, le=100)
    control_period_s: float = Field(0.01, ge=0.001, le=0.1)
    initial_mode: Literal["base", "elbow", "fingers"] = "base"
    #: voice step halving (bisection): a nudge that reverses the joint's last nudge halves its
    #: step, down to nudge_min x K_h; a mode switch or nudge_reset_s without a nudge restores K_h
    nudge_halving: bool = False
    nudge_min: float = Field(0.125, gt=0, le=1)
    nudge_reset_s: float = Field(3.0, gt=0)
    nudge_reset_on_mode: bool = True
    #: > 1: the step grows back by this factor (up to K_h) from the third nudge in a row the
    #: same way (Rprop-like); 1 = off, the step only halves
    nudge_growth: float = Field(1.0, ge=1, le=4)
    #: a pose word (grip, open, ...) restores K_h for every joint: what follows a pose (the
    #: lift after the grip) is a new sub-task, not the bisection of the last target
    nudge_reset_on_pose: bool = False


class DiscreteControl(_Control):
    TAG = "discrete"
    LABEL = "design = 'discrete'"

    design: Literal["discrete"] = "discrete"


class VoiceGatedControl(_Control):
    TAG = "voice_gated"
    LABEL = "design = 'voice_gated'"

    design: Literal["voice_gated"] = "voice_gated"
    #: |p_r - p_l| / (p_r + p_l) needed to move; unset: the per-wearer margin of the bundle's
    #: calibration (its manifest's `gate` trade-off) at gate_rest_budget
    gate_margin: Optional[float] = Field(None, ge=0, lt=1)
    #: margin from the bundle: the lowest margin whose steps at rest stayed within this share of
    #: the calibration session's rest decisions
    gate_rest_budget: float = Field(0.1, ge=0, le=1)
    #: seconds after it opened that the gate closes by itself (0: only stop / pose)
    gate_timeout_s: float = Field(0.0, ge=0, le=600)
    #: the gate is open from the start for the initial mode (the mode shown)
    gate_at_start: bool = True
    #: evidence accumulation (a leaky integrator) of the left-vs-right evidence,
    #: e = leak e + (1 - leak) x; 0 = each decision alone
    evidence_leak: float = Field(0.0, ge=0, lt=1)


class VelocityControl(_Control):
    TAG = "velocity"
    LABEL = "design = 'velocity'"

    design: Literal["velocity"] = "velocity"
    #: a = sign(e) min(1, gain (|e| - dead band)), e the (leaky) p_r - p_l
    velocity_gain: float = Field(2.0, gt=0, le=100)
    velocity_dead_band: float = Field(0.1, ge=0, lt=1)
    #: evidence accumulation of p_r - p_l, as VoiceGatedControl.evidence_leak
    evidence_leak: float = Field(0.0, ge=0, lt=1)


class GoalSelectControl(_Control):
    TAG = "goal_select"
    LABEL = "design = 'goal_select'"

    design: Literal["goal_select"] = "goal_select"
    #: |accumulated log(p_left / p_right)| that chooses a side; unset: the wearer's own rule
    #: (threshold, weighting, leak), from the bundle's calibration (manifest
    #: `selection.tradeoff`) at selection_rest_budget
    selection_threshold: Optional[float] = Field(None, gt=0, le=100)
    #: with selection_threshold set: "none" (the log-ratio) or "not_idle" (times 1 - p_idle)
    selection_weighting: Literal["none", "not_idle"] = "none"
    #: with selection_threshold set: the sum forgets this share of itself per decision,
    #: e = (1 - selection_leak) e + x (0: a plain sum, the SPRT)
    selection_leak: float = Field(0.0, ge=0, lt=1)
    #: threshold from the bundle: the most bits per minute among those whose false selections
    #: at rest stayed within this many a minute on the calibration session
    selection_rest_budget: float = Field(1.0, ge=0, le=60)
    #: one decision's log-ratio is clipped to +-this (no single window decides alone)
    evidence_clip: float = Field(2.0, gt=0, le=20)
    #: evidence counts from this long after the set in play changed (the wearer sees the change)
    selection_dead_s: float = Field(0.5, ge=0, le=10)
    #: a model of the autonomy's vision error: per episode each candidate's perceived bearing
    #: (base yaw) is off by a draw from N(0, this) (rad), from a stream of its own; the grasp plan
    #: is built on the perceived bearing, the physics keeps the true cup (0: exact vision)
    vision_error_rad: float = Field(0.0, ge=0, le=0.5)
    #: the paper's law for fine adjustment of the base while the proposed / confirmed candidate
    #: is approached (phases "proposed" and "reach"): the base target is the plan's plus an
    #: offset moved by K_a * a(t) + K_h * H(t) each decision (brave_sim.control.goal_selection)
    fine_adjust: bool = False


CONTROL_KINDS = Kinds("control", {"design": (("discrete", "voice_gated", "velocity", "goal_select"), "discrete")},
                      lambda values: values["design"], DiscreteControl, VoiceGatedControl, VelocityControl,
                      GoalSelectControl)
#: the type of `Scenario.control`: one of the four designs
ControlConfig = CONTROL_KINDS.type
