"""How the decoder's output becomes the â(t) of the HITL law (`control.design`, issue 17 item 3).

θ(t+1) = θ(t) + K_a·â(t) + K_h·H(t) holds in every design; they differ only in what â is:

* `discrete` (the default, as before): â ∈ {-1, 0, +1} from the decoder's 3-class label at its
  operating point (threshold / Schmitt trigger); the decision passes through unchanged.
* `voice_gated`: a voice word hands the active joint to imagery. A mode word (the word the user
  already says to pick a joint, also one naming the active mode), "go", and with
  `gate_at_start` the start of the run open the gate; "stop", a pose word, or `gate_timeout_s`
  since it opened close it. While open the decoder only decides left vs right, where it is
  strongest: m = (p_right − p_left) / (p_right + p_left) (idle renormalised away), accumulated
  as e(t) = λ·e(t−1) + (1 − λ)·m (λ = `evidence_leak`; 0 = each decision alone; restarted when
  the gate opens), â = sign(e) when |e| ≥ `gate_margin`, else 0. Unless the scenario sets the
  margin it is the wearer's own: the lowest margin whose steps at rest stayed within
  `gate_rest_budget` on the calibration session (the bundle manifest's `gate` trade-off,
  research/study/round6/gate_margins.py). While closed the decision is the discrete one.
* `velocity`: â is continuous: e(t) = λ·e(t−1) + (1 − λ)·(p_right − p_left) (λ =
  `evidence_leak`), â = 0 inside the dead band |e| < `velocity_dead_band`, else
  sign(e)·min(1, `velocity_gain`·(|e| − dead band)).

Every shaped decision keeps the decoder's probabilities; its label is the sign of â (what the
user sees decoded and may reject).
"""
from __future__ import annotations

import math

from brave_sim.errors import BraveError
from brave_sim.interfaces import Decision

DESIGNS = ("discrete", "voice_gated", "velocity", "goal_select")


def _direction(label_sign: float) -> str:
    return "right" if label_sign > 0 else "left" if label_sign < 0 else "idle"


class Discrete:
    """Today's design: the decoder's own 3-class decision is the action."""

    name = "discrete"
    #: the decision reaches the arm as the decoder gave it (no shaping; the summary as before)
    shapes_decisions = False
    #: the decision's action moves the arm (goal selection's does not: its proposals do)
    moves_on_decisions = True

    def shape(self, decision: Decision, t: float) -> Decision:
        return decision

    def hear(self, command, t: float) -> None:
        return None

    def summary(self) -> dict:
        return {}


def lr_margin(probabilities: dict) -> float:
    """(p_right − p_left) / (p_right + p_left): the left-vs-right evidence with idle left out."""
    left, right = float(probabilities.get("left", 0.0)), float(probabilities.get("right", 0.0))
    total = left + right
    return (right - left) / total if total > 1e-12 else 0.0


class Evidence:
    """A leaky integrator e = leak·e + (1 − leak)·x (leak 0: e = x)."""

    def __init__(self, leak: float = 0.0):
        if not 0.0 <= leak < 1.0:
            raise ValueError("evidence leak must be in [0, 1)")
        self.leak, self.value = float(leak), 0.0

    def add(self, x: float) -> float:
        self.value = self.leak * self.value + (1.0 - self.leak) * float(x)
        return self.value

    def reset(self) -> None:
        self.value = 0.0


class VoiceGated:
    """Imagery drives the active joint, left vs right only, between a gate word and its end."""

    name = "voice_gated"
    shapes_decisions = True
    moves_on_decisions = True

    def __init__(self, margin: float, timeout_s: float = 0.0, at_start: bool = True, events=None,
                 leak: float = 0.0):
        if not 0.0 <= margin < 1.0:
            raise ValueError("gate margin must be in [0, 1)")
        self.margin, self.timeout_s, self.events = float(margin), float(timeout_s), events
        self.evidence = Evidence(leak)
        self.open_since: float | None = 0.0 if at_start else None
        self.opened = int(at_start)
        self.gated_decisions = 0
        self.closed_by: dict[str, int] = {}

    @property
    def is_open(self) -> bool:
        return self.open_since is not None

    def _open(self, t: float, why: str) -> None:
        self.open_since = t
        self.evidence.reset()
        self.opened += 1
        self._log(t, True, why)

    def _close(self, t: float, why: str) -> None:
        if self.open_since is None:
            return
        self.open_since = None
        self.closed_by[why] = self.closed_by.get(why, 0) + 1
        self._log(t, False, why)

    def _log(self, t: float, is_open: bool, why: str) -> None:
        if self.events is not None:
            self.events.log({"event": "gate", "t": t, "open": is_open, "why": why})

    def hear(self, command, t: float) -> None:
        """A heard word: a mode word or "go" (re)opens the gate, "stop" or a pose closes it."""
        if command.kind in ("mode", "go"):
            self._open(t, command.kind)
        elif command.kind in ("stop", "pose"):
            self._close(t, command.kind)

    def shape(self, decision: Decision, t: float) -> Decision:
        if self.is_open and self.timeout_s > 0 and t - self.open_since >= self.timeout_s:
            self._close(t, "timeout")
        if not self.is_open:
            return decision
        self.gated_decisions += 1
        m = self.evidence.add(lr_margin(decision.probabilities))
        sign = int(math.copysign(1, m)) if abs(m) >= self.margin and m != 0.0 else 0
        return Decision(decision.t, _direction(sign), sign, abs(m), decision.probabilities,
                        decision.latency_s)

    def summary(self) -> dict:
        return {"gate_margin": self.margin, "evidence_leak": self.evidence.leak, "gate_opened": self.opened,
                "gated_decisions": self.gated_decisions, "gate_closed_by": dict(self.closed_by)}


class Velocity:
    """A continuous â from the decoder's probabilities, with a dead band and optional leak."""

    name = "velocity"
    shapes_decisions = True
    moves_on_decisions = True

    def __init__(self, gain: float, dead_band: float, leak: float = 0.0):
        if not gain > 0 or not 0 <= dead_band < 1:
            raise ValueError("velocity needs gain > 0 and a dead band in [0, 1)")
        self.gain, self.dead_band = float(gain), float(dead_band)
        self.evidence = Evidence(leak)
        self.moving_decisions = 0

    def speed(self, probabilities: dict) -> float:
        """â for one decision's probabilities (updates the accumulated evidence)."""
        diff = float(probabilities.get("right", 0.0)) - float(probabilities.get("left", 0.0))
        e = self.evidence.add(diff)
        excess = abs(e) - self.dead_band
        if excess <= 0:
            return 0.0
        return math.copysign(min(1.0, self.gain * excess), e)

    def shape(self, decision: Decision, t: float) -> Decision:
        a = self.speed(decision.probabilities)
        self.moving_decisions += int(a != 0.0)
        return Decision(decision.t, _direction(a), a, abs(a), decision.probabilities,
                        decision.latency_s)

    def hear(self, command, t: float) -> None:
        return None

    def summary(self) -> dict:
        return {"velocity_moving_decisions": self.moving_decisions}


def gate_margin_of(decoder, leak: float, rest_budget: float, origin: str = "scenario") -> float | None:
    """The wearer's margin from its bundle's calibration trade-off (manifest `gate.tradeoff`:
    rows of leak, margin, rest_moves): the lowest margin at this leak whose steps at rest stayed
    within `rest_budget` (the largest tried when none did); None without a trade-off."""
    manifest = getattr(decoder, "manifest", None) or {}
    rows = (manifest.get("gate") or {}).get("tradeoff")
    if not rows:
        return None
    at_leak = [r for r in rows if abs(float(r.get("leak", 0.0)) - leak) < 1e-9]
    if not at_leak:
        leaks = ", ".join(sorted({str(r.get("leak", 0.0)) for r in rows}))
        raise BraveError(f"{origin}: the bundle's gate calibration holds evidence_leak {leaks}; "
                         f"control.evidence_leak = {leak} is not one of them.")
    within = [r for r in at_leak if r["rest_moves"] is not None and r["rest_moves"] <= rest_budget]
    pick = min(within, key=lambda r: r["margin"]) if within else max(at_leak, key=lambda r: r["margin"])
    return float(pick["margin"])


def make_design(control, decoder, events=None, origin: str = "scenario", *, scene=None):
    """The design a scenario's [control] table names, for one episode (`scene`: what
    goal_select needs of the twin, a GoalScene)."""
    if control.design == "discrete":
        return Discrete()
    if control.design == "goal_select":
        from brave_sim.control.goal_selection import GoalSelect, selection_rule_of

        if scene is None or len(scene.plans) < 2:
            raise BraveError(f"{origin}: control.design = 'goal_select' needs task.candidates >= 2 "
                             "and the twin (the simulated back-end or a shadow twin) to see them.")
        rule = {"threshold": control.selection_threshold, "weighting": control.selection_weighting,
                "leak": control.selection_leak}
        if control.selection_threshold is None and control.ka > 0:
            own = selection_rule_of(decoder, control.selection_rest_budget, origin)
            if own is None:
                raise BraveError(f"{origin}: control.design = 'goal_select' needs control.selection_threshold, "
                                 "or a decoder bundle whose manifest holds a calibrated selection trade-off "
                                 "(brave calibrate, or python -m research.study.selection_thresholds, writes one).")
            rule = {k: own[k] for k in ("threshold", "weighting", "leak")}
        return GoalSelect(scene.plans, scene.plan_targets, scene.start, rule["threshold"] or 1.0,
                          clip=control.evidence_clip, dead_s=control.selection_dead_s,
                          use_decoder=control.ka > 0, events=events, weighting=rule["weighting"],
                          leak=rule["leak"], fine_adjust=control.fine_adjust, ka=control.ka,
                          kh=control.kh, limits=getattr(scene, "limits", None),
                          vision_errors=(getattr(scene, "vision_errors", None)
                                         if control.vision_error_rad > 0 else None))
    if control.design == "voice_gated":
        margin = control.gate_margin
        if margin is None:
            margin = gate_margin_of(decoder, control.evidence_leak, control.gate_rest_budget, origin)
        if margin is None:
            raise BraveError(f"{origin}: control.design = 'voice_gated' needs control.gate_margin, "
                             "or a decoder bundle whose manifest holds a calibrated gate margin "
                             "(python -m research.study.round6.gate_margins writes one).")
        return VoiceGated(margin, control.gate_timeout_s, control.gate_at_start, events,
                          leak=control.evidence_leak)
    return Velocity(control.velocity_gain, control.velocity_dead_band, control.evidence_leak)
