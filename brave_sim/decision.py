"""The decision stage: the decoder (a bundle's OnlineDecoder or the simulated decoder model),
asked at the decision rate, and taught by the user's corrections when it adapts online.

Bad EEG decides nothing (every decision is idle while the EEG stage reports faults), a
simulated decoder's unconfident non-idle decisions fall under the scenario's threshold, and
every decision is counted against the user's intent for the summary. It lives here, not in
brave_sim/decode, because that package loads torch and the ensemble on import, which a run
with the simulated decoder never needs.
"""
from __future__ import annotations

import inspect
import time

import numpy as np

from brave_sim.interfaces import ACTION_OF_CLASS, Decision

#: The label a "no" implies for a decoder whose adapt() knows no partial labels.
_OPPOSITE = {"left": "right", "right": "left"}


class DecisionStage:
    """Asks the decoder for a decision, holds it idle on bad EEG, counts and logs it."""

    def __init__(self, decoder, eeg, events, recorder=None, *, simulated: bool = False,
                 threshold: float = 0.0, adapting: bool = False, design=None):
        self.decoder, self.eeg, self.events, self.recorder = decoder, eeg, events, recorder
        #: the control design (brave_sim.control.designs) that turns the decoder's decision
        #: into the action the arm is told; None: the decision as the decoder gave it
        self.design = design
        self.simulated, self.threshold, self.adapting = simulated, threshold, adapting
        self.decisions = 0
        self.correct = 0
        self.by_intent: dict = {}  # intent -> [decided as intended, decisions]
        self.latencies: list[float] = []  # seconds per decoder.decide
        self.fault_decisions = 0  # decisions held idle because the EEG was bad
        self.adaptations = 0  # corrections that changed the decoder

    def decide(self, t: float, intent: str, mode: str) -> Decision | None:
        """The decision at `t` (None: the decoder has no window yet); `intent` is only scored."""
        started = time.perf_counter()
        decision = self.decoder.decide(t)
        elapsed = time.perf_counter() - started
        if decision is None:
            return None
        if (self.simulated and decision.label != "idle"
                and decision.confidence < self.threshold):
            decision = Decision(decision.t, "idle", ACTION_OF_CLASS["idle"], decision.confidence,
                                decision.probabilities, decision.latency_s)
        raw_label = decision.label
        if self.design is not None:
            decision = self.design.shape(decision, t)
        bad_eeg = bool(self.eeg.bad)
        if bad_eeg:  # bad data decides nothing: the arm holds until the EEG is clean again
            self.fault_decisions += 1
            if decision.label != "idle":
                decision = Decision(decision.t, "idle", ACTION_OF_CLASS["idle"], 0.0,
                                    decision.probabilities, decision.latency_s)
        self.eeg.mark(decision.label)
        self.decisions += 1
        self.correct += int(decision.label == intent)
        hits = self.by_intent.setdefault(intent, [0, 0])
        hits[0] += int(decision.label == intent)
        hits[1] += 1
        self.latencies.append(elapsed)
        event = {"event": "decision", "t": t, "label": decision.label, "intent": intent,
                 "confidence": round(decision.confidence, 3), "mode": mode}
        if self.design is not None and self.design.name != "discrete":
            event["decoded"] = raw_label  # the decoder's own label, before the design shaped it
            event["action"] = round(float(decision.action), 4)
        if bad_eeg:
            event["eeg_fault"] = sorted(self.eeg.bad)
        self.events.log(event)
        if self.recorder is not None:
            self.recorder.decision(t, decision, intent)
        return decision

    def observe_intent(self, intent: str, t: float) -> None:
        """The simulated decoder decides from the true intent (a model); a real one ignores it."""
        if hasattr(self.decoder, "observe_intent"):
            self.decoder.observe_intent(intent, t)

    def learn_from(self, answer: dict | None, t: float) -> None:
        """Hand the window behind the judged decision to the decoder, labelled by the user.

        Only a correction ("yes"/"no") of an adapting decoder teaches. A decoder whose adapt()
        takes `accepted` gets the decoded label and the verdict (a "no" is the partial label
        "not this class": the user also rejects movements begun while it wanted rest); an older
        one gets the decoded label for a "yes" and the other direction for a "no"."""
        if answer is None or answer["event"] != "correction" or not self.adapting:
            return
        decoded = answer["decoded"]
        partial = "accepted" in inspect.signature(self.decoder.adapt).parameters
        label = decoded if answer["accepted"] or partial else _OPPOSITE.get(decoded)
        window = self.eeg.window_of(decoded)
        if label is None or window is None:
            return
        ica = getattr(self.decoder, "ica_matrix", None)
        if ica is not None:
            window = np.asarray(ica, float) @ window
        if partial:
            updated = bool(self.decoder.adapt(window.astype(np.float32), label,
                                              accepted=bool(answer["accepted"])))
        else:
            updated = bool(self.decoder.adapt(window.astype(np.float32), label))
        self.adaptations += int(updated)
        self.events.log({"event": "adapt", "t": t, "decoded": decoded, "label": label,
                         "accepted": answer["accepted"], "updated": updated})
