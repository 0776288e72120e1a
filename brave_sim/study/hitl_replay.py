"""What each decision did to the arm once the human's corrections are counted, from events.jsonl.

The loop logs every decision (decoded label, the user's intent) and every controller event
(nudges, "no"/"yes" corrections, mode switches, stop/go) in the order they happened. Replaying
that log with the rules of `brave_sim.control.HITLController` (a rejection cancels every
decision the correction event lists in `undone_t` (older logs without it: the latest action,
every step of its run of one label, as the controller does) and vetoes
its label until the decoder changes its mind; nudges sum into H(t) for
the next step; stop freezes everything) gives, per decision, the direction the active joint
was finally moved in: K_a·a(t) + K_h·H(t) with rejected steps cancelled.

That is the "with HITL corrections" outcome; the decoder's label alone is the "without".
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brave_sim.control.hitl import RUN_GAP_S
from brave_sim.interfaces import ACTION_OF_CLASS


@dataclass
class DecisionOutcomes:
    """Per decision: time, decoded label, intent, and both directions (-1/0/+1)."""

    t: np.ndarray
    decoded: np.ndarray
    intent: np.ndarray
    #: what the user wanted this step: the nudge direction when one was applied, else the intent
    wanted: np.ndarray
    #: where the step moved the active joint after vetoes, undone rejections and nudges
    executed: np.ndarray
    #: decisions whose step a later "no" undid, or that a veto blocked
    cancelled: np.ndarray

    @property
    def correct_without_hitl(self) -> np.ndarray:
        return self.decoded == self.intent

    @property
    def correct_with_hitl(self) -> np.ndarray:
        return self.executed == self.wanted

    def __len__(self) -> int:
        return int(self.t.size)




def _sign(x: float) -> int:
    return int(np.sign(round(x, 12)))


def replay_decisions(events: list[dict], ka: float, kh: float) -> DecisionOutcomes:
    """Replay the controller's HITL rules over the event log (events in log order)."""
    t, decoded, intent, wanted, step_a, step_h, cancelled = _replay(events)
    executed = [_sign(ka * a + kh * h) for a, h in zip(step_a, step_h)]
    return DecisionOutcomes(
        t=np.asarray(t, float), decoded=np.asarray(decoded, dtype=object),
        intent=np.asarray(intent, dtype=object), wanted=np.asarray(wanted, int),
        executed=np.asarray(executed, int), cancelled=np.asarray(cancelled, bool))


def replay_steps(events: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Per decision, the decoded action that stood (-1/0/+1, after rejections and vetoes) and
    the nudge sum H applied with it: what K_a and K_h multiplied (the decoder's share)."""
    _, _, _, _, step_a, step_h, _ = _replay(events)
    return np.asarray(step_a, float), np.asarray(step_h, float)


def _replay(events: list[dict]):
    t, decoded, intent, wanted, step_a, step_h, cancelled = [], [], [], [], [], [], []
    pending_h, stopped = 0.0, False
    veto: str | None = None
    run: list[int] = []  # the steps of the latest decoded action (one run of one label)
    for ev in events:
        kind = ev.get("event")
        if kind == "nudge":
            pending_h += float(ev.get("value", 0) or 0)
        elif kind == "stop":
            stopped, pending_h = True, 0.0
        elif kind == "go":
            stopped = False
        elif kind == "mode":
            pending_h, run, veto = 0.0, [], None
        elif kind == "correction":
            if ev.get("accepted"):
                veto = None
            else:
                undone_t = ev.get("undone_t")
                if undone_t is not None:  # the controller names every decision it cancelled
                    times = {round(float(x), 6) for x in undone_t}
                    for i, when in enumerate(t):
                        if step_a[i] != 0 and round(when, 6) in times:
                            step_a[i] = 0
                            cancelled[i] = True
                else:  # older logs: the latest action, whole, as the controller does
                    for i in run:
                        step_a[i] = 0
                        cancelled[i] = True
                veto = ev.get("decoded")
                run = []
        elif kind == "decision":
            label = str(ev.get("label", "idle"))
            want_intent = str(ev.get("intent", "idle"))
            t.append(float(ev.get("t", 0.0)))
            decoded.append(label)
            intent.append(want_intent)
            if stopped:
                pending_h = 0.0
                wanted.append(ACTION_OF_CLASS.get(want_intent, 0))
                step_a.append(0)
                step_h.append(0.0)
                cancelled.append(ACTION_OF_CLASS.get(label, 0) != 0)
                continue
            if veto is not None and label != veto:
                veto = None
            action = ACTION_OF_CLASS.get(label, 0) if label != veto else 0
            blocked = label == veto and ACTION_OF_CLASS.get(label, 0) != 0
            wanted.append(_sign(pending_h) if pending_h else ACTION_OF_CLASS.get(want_intent, 0))
            step_a.append(action)
            step_h.append(pending_h)
            cancelled.append(blocked)
            if action != 0:
                same = run and decoded[run[-1]] == label and t[-1] - t[run[-1]] <= RUN_GAP_S + 1e-9
                run = (run if same else []) + [len(step_a) - 1]
            pending_h = 0.0
    return t, decoded, intent, wanted, step_a, step_h, cancelled
