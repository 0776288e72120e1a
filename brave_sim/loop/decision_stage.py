"""The decision stage: the decoder (a bundle's OnlineDecoder or a decoder model) takes the EEG
stage's filtered chunk and is asked for a decision at the decision rate; an adapting decoder is
taught by the user's corrections.

Bad EEG decides nothing (the decision is idle while the chunk has faults), a simulated
decoder's unconfident non-idle decisions fall under the scenario's threshold, and every
decision is counted against the user's intent for the summary. When the decoder adapts, the
stage keeps the last seconds of filtered EEG (`AdaptationHistory`) so that a "yes"/"no" heard
a second later finds the window of the decision it judges.
"""
from __future__ import annotations

import time

import numpy as np

from brave_sim.interfaces import ACTION_OF_CLASS, Adaptable, Answer, Correction, Decision, IntentObserver

_IDLE = ACTION_OF_CLASS["idle"]


class DecisionStage:
    """Feeds the decoder, asks it for a decision, holds it idle on bad EEG, counts and logs it.

    `adapting`: the decoder is an `Adaptable` taught by corrections; `n_channels` and `sfreq`
    (the source's) size the history that needs."""

    def __init__(self, decoder, events, recorder=None, *, simulated: bool = False,
                 threshold: float = 0.0, adapting: bool = False, design=None,
                 n_channels: int = 0, sfreq: float = 0.0):
        self.decoder, self.events, self.recorder = decoder, events, recorder
        #: the control design (brave_sim.control.designs) that turns the decoder's decision
        #: into the action the arm is told; None: the decision as the decoder gave it
        self.design = design
        self._shaped = design is not None and design.shapes_decisions
        self._scores_raw = design is not None and not design.moves_on_decisions
        self.simulated, self.threshold = simulated, threshold
        self.adapting = adapting and isinstance(decoder, Adaptable)
        self.history: AdaptationHistory | None = None
        if self.adapting:
            self.history = AdaptationHistory(n_channels, int(decoder.window), int(3 * sfreq))
            self._ica = np.asarray(decoder.ica_matrix, float)
        self._observes = isinstance(decoder, IntentObserver)
        self.decisions = 0
        self.correct = 0
        self.by_intent: dict = {}  # intent -> [decided as intended, decisions]
        self.latencies: list[float] = []  # seconds per decoder.decide
        self.fault_decisions = 0  # decisions held idle because the EEG was bad
        self.adaptations = 0  # corrections that changed the decoder

    def observe_intent(self, intent: str, t: float) -> None:
        """The simulated decoder decides from the true intent (a model); a real one ignores it."""
        if self._observes:
            self.decoder.observe_intent(intent, t)

    def decide(self, t: float, eeg, intent: str, mode: str) -> Decision | None:
        """The decision at `t` on the EEG read for it (`eeg`: the EEG stage's, None: no source);
        None while the decoder has no window yet. `intent` is only scored."""
        if eeg is not None:
            self.decoder.push(eeg.chunk)
            if self.history is not None and eeg.chunk.n_samples:
                self.history.add(eeg.chunk.data)
        started = time.perf_counter()
        decision = self.decoder.decide(t)
        elapsed = time.perf_counter() - started
        if decision is None:
            return None
        if (self.simulated and decision.label != "idle"
                and decision.confidence < self.threshold):
            decision = Decision(decision.t, "idle", _IDLE, decision.confidence,
                                decision.probabilities, decision.latency_s)
        raw_label = decision.label
        if self.design is not None:
            decision = self.design.shape(decision, t)
        faults = eeg.faults if eeg is not None else None
        if faults:  # bad data decides nothing: the arm holds until the EEG is clean again
            self.fault_decisions += 1
            if decision.label != "idle":
                decision = Decision(decision.t, "idle", _IDLE, 0.0,
                                    decision.probabilities, decision.latency_s)
        label = decision.label
        if self.history is not None:
            self.history.mark(label)
        self.decisions += 1
        # goal selection moves nothing on a decision (its â is 0): the decoder's own label is
        # what it got right or wrong
        hit = int((raw_label if self._scores_raw else label) == intent)
        self.correct += hit
        hits = self.by_intent.get(intent)
        if hits is None:
            hits = self.by_intent[intent] = [0, 0]
        hits[0] += hit
        hits[1] += 1
        self.latencies.append(elapsed)
        event = {"event": "decision", "t": t, "label": label, "intent": intent,
                 "confidence": round(decision.confidence, 3), "mode": mode}
        if self._shaped:
            event["decoded"] = raw_label  # the decoder's own label, before the design shaped it
            event["action"] = round(float(decision.action), 4)
        if faults:
            event["eeg_fault"] = sorted(faults)
        self.events.log(event)
        if self.recorder is not None:
            self.recorder.decision(t, decision, intent)
        return decision

    def learn_from(self, answer: Answer | None, t: float) -> None:
        """Hand the window behind the judged decision to an adapting decoder, with the user's
        verdict: a "yes" labels it, a "no" is the partial label "not this class" (the user also
        rejects movements begun while it wanted rest). Other answers teach nothing."""
        if not self.adapting or not isinstance(answer, Correction):
            return
        decoded = answer.decoded
        window = self.history.window_of(decoded)
        if window is None:
            return
        window = self._ica @ window
        updated = bool(self.decoder.adapt(window.astype(np.float32), decoded, accepted=bool(answer.accepted)))
        self.adaptations += int(updated)
        self.events.log({"event": "adapt", "t": t, "decoded": decoded, "label": decoded,
                         "accepted": answer.accepted, "updated": updated})


class AdaptationHistory:
    """The last few seconds of filtered EEG, and where each decision's window ended in it, so
    a correction heard a second later finds the window of the decision it judges."""

    def __init__(self, n_channels: int, window: int, keep: int):
        self.window = window
        self._data = np.zeros((n_channels, window + keep), np.float32)
        self._n = 0  # samples seen in all
        self._marks: list[tuple[str, int]] = []

    def add(self, data: np.ndarray) -> None:
        n, size = data.shape[1], self._data.shape[1]
        if n >= size:
            self._data[:] = data[:, -size:]
        else:
            self._data = np.roll(self._data, -n, axis=1)
            self._data[:, -n:] = data
        self._n += n

    def mark(self, label: str) -> None:
        self._marks.append((label, self._n))
        if len(self._marks) > 64:
            del self._marks[:32]

    def window_of(self, label: str) -> np.ndarray | None:
        """The window that ended at the latest decision for `label` (None: not held any more)."""
        for decided, end in reversed(self._marks):
            if decided == label:
                back = self._n - end  # samples that came after it
                size = self._data.shape[1]
                if end < self.window or back + self.window > size:
                    return None
                stop = size - back
                return self._data[:, stop - self.window:stop].astype(float)
        return None
