"""A MODEL of a decoder's temporal behaviour (not a decoder): a semi-Markov model of the decoded
label given the user's intent, fitted on a real decoder's decisions (research.study.temporal_fit).

The confusion model (decoder_model.py) draws every decision independently; a real decoder
does not: it needs a second or two of imagery before it follows, then holds a movement for runs
of some length with gaps, runs on after the user lets go, and starts short false movements
while the user rests. This model draws exactly those, per 15 Hz decision, from discrete hazards
(the chance per decision that the next thing happens, by how many decisions the current state
has lasted):

* latency: at each movement intent the decoder follows (with the share of the real one's
  cues of that side it followed) after a latency drawn from the real one's latencies, or not at all;
* `follow_break`: a followed run ends, by its length; `refollow`: the decoder takes the
  movement up again, by decisions since the last run ended;
* `release`: a run that no longer matches the intent (the user let go, or turned) ends, by
  decisions since the intent changed;
* `rest_onset` / `wrong_onset`: a false movement starts at rest / a wrong-way movement during
  imagery (constant per decision); `spurious_break`: such a run ends, by its length.

`quality` q in [0, 1] moves the model from the fitted decoder (q = 0) toward a perfect one
(q = 1: follows every intent at the next decision, never breaks a run, lets go at once, no
false or wrong-way movement), keeping the fitted shapes: the share of intents followed
p -> p + q (1 - p), the latencies and the release times scaled by (1 - q) (the same
distribution, faster), run breaks and false / wrong-way onsets h -> (1 - q) h, re-follows
h -> h + q (1 - h); false movements that still happen last as long as fitted.
`quality_for_accuracy` finds the q whose balanced accuracy of independent decisions on the
fit's reference cue protocol (rest and imagery of a random side alternating, the replayed
runs' median durations) is a given value: the accuracy knob (`decoder.temporal_accuracy`). Summaries name it "simulated (temporal model ...)".
"""
from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np

from brave_sim.interfaces import ACTION_OF_CLASS, CLASSES, Decision

#: The shipped fit (research/study/fit_decoder_model.py: replayed EEGMMIDB, per subject + pooled).
DEFAULT_FIT = Path(__file__).with_name("temporal_decoder_fit.json")
MOVES = ("left", "right")
#: hazards by age (the onset is a latency, below); "release" is scaled in time, not in size
HAZARDS = ("refollow", "release", "spurious_break", "follow_break")
#: seconds of the reference cue protocol the accuracy knob is calibrated on (and its seed)
REFERENCE_S = 14400.0
REFERENCE_SEED = 12345


def _other(label: str) -> str:
    return "right" if label == "left" else "left"


class TemporalParams:
    """The fitted hazards of one subject (or pooled), moved toward perfect by `quality`."""

    def __init__(self, fit: dict, quality: float = 0.0):
        if not 0.0 <= quality <= 1.0:
            raise ValueError("quality must be in [0, 1]")
        self.fit, self.quality = fit, float(quality)
        q = self.quality
        self.hazards = {}
        for name in HAZARDS:
            h = np.asarray(fit["hazards"][name]["per_decision"] + [fit["hazards"][name]["tail"]], float)
            self.hazards[name] = {"refollow": h + q * (1.0 - h), "follow_break": (1.0 - q) * h}.get(name, h).tolist()
        # release times scaled by (1 - q): the hazard at age a is the fitted one at a / (1 - q)
        self.time_scale = 1.0 - q
        self.follow_share = {m: float(v) + q * (1.0 - float(v)) for m, v in fit["follow_share"].items()}
        self.latencies = np.asarray(fit["latency_decisions"], float) * (1.0 - q)
        self.rest_onset = (1.0 - q) * float(fit["hazards"]["rest_onset"]["tail"])
        self.wrong_onset = (1.0 - q) * float(fit["hazards"]["wrong_onset"]["tail"])
        self.p_left = float(fit.get("false_left_share", 0.5))

    def h(self, name: str, age: int) -> float:
        if name == "release":
            if self.time_scale <= 0:
                return 1.0
            age = int(age / self.time_scale)
        values = self.hazards[name]
        return values[age] if age < len(values) else values[-1]


class TemporalState:
    """One decoder's state: its last label, how long it has held it, and the intent's age.

    `step` walks one decision; every chance it takes is a question `ask(name, age)` (did the
    hazard `name` fire at this age?), so the fit (temporal_fit.py) walks the same states over a
    real decoder's labels and counts the answers, and the simulation draws them."""

    def __init__(self):
        self.label, self.kind, self.run_age = "idle", None, 0
        self.intent, self.intent_age, self.followed, self.gap_age = "idle", 0, False, 0
        self.serial = 0  # counts intent changes (a new latency is drawn for each)

    def step(self, intent: str, ask) -> str:
        """The decoded label of the next decision, the user intending `intent` now."""
        if intent != self.intent:
            self.intent, self.intent_age, self.followed, self.gap_age = intent, 0, False, 0
            self.serial += 1
            if self.label != "idle":
                if self.label == intent:
                    self.kind, self.followed = "follow", True
                else:
                    self.kind = "tail"
        else:
            self.intent_age += 1
        ended = None
        if self.label != "idle":
            name, age = {"follow": ("follow_break", self.run_age),
                         "tail": ("release", self.intent_age)}.get(self.kind, ("spurious_break", self.run_age))
            if not ask(name, age):
                self.run_age += 1
                return self.label
            if self.kind == "follow":
                self.gap_age = 0
            ended, self.label, self.kind, self.run_age = self.label, "idle", None, 0
        if intent in MOVES:
            if ended != intent:
                if ask(*(("refollow", self.gap_age) if self.followed else ("onset", self.intent_age))):
                    self.label, self.kind, self.run_age, self.followed = intent, "follow", 1, True
                    return intent
            if self.followed:
                self.gap_age += 1
            if ask("wrong_onset", 0):
                self.label, self.kind, self.run_age = _other(intent), "wrong", 1
        elif ask("rest_onset", 0):
            self.label = "left" if ask("false_left", 0) else "right"
            self.kind, self.run_age = "false", 1
        return self.label


class Drawn:
    """The simulation's answers: each hazard drawn from `params` with `rng`."""

    def __init__(self, params: TemporalParams, rng: np.random.Generator, state: TemporalState):
        self.p, self.rng, self.u, self.state = params, rng, rng.random, state
        self.constant = {"rest_onset": params.rest_onset, "wrong_onset": params.wrong_onset,
                         "false_left": params.p_left}
        self._serial, self._latency = -1, math.inf

    def __call__(self, name: str, age: int) -> bool:
        if name == "onset":  # one draw per intent: follows (after a latency) or not at all
            if self._serial != self.state.serial:
                self._serial = self.state.serial
                follows = (self.u() < self.p.follow_share.get(self.state.intent, 0.0)
                           and self.p.latencies.size)
                self._latency = (math.floor(self.p.latencies[self.rng.integers(self.p.latencies.size)])
                                 if follows else math.inf)
            return age >= self._latency
        h = self.constant[name] if name in self.constant else self.p.h(name, age)
        return self.u() < h


def simulate(params: TemporalParams, intents, rng: np.random.Generator) -> np.ndarray:
    """The model's decoded labels for a sequence of per-decision intents."""
    state = TemporalState()
    ask = Drawn(params, rng, state)
    return np.array([state.step(str(i), ask) for i in intents], dtype=object)


def reference_intents(fit: dict, seconds: float = REFERENCE_S, seed: int = REFERENCE_SEED) -> np.ndarray:
    """The fit's cue protocol per decision: rest, then imagery of a random side, alternating."""
    proto, rate = fit["reference_protocol"], float(fit["decision_rate_hz"])
    rng = np.random.default_rng(seed)
    out: list[str] = []
    while len(out) < seconds * rate:
        out += ["idle"] * int(round(proto["rest_s"] * rate))
        out += [str(rng.choice(MOVES))] * int(round(proto["imagery_s"] * rate))
    return np.array(out, dtype=object)


def independent_balanced_accuracy(decoded, intended, rate_hz: float, window_s: float) -> float:
    """Balanced accuracy (mean per-class recall) of the decisions whose windows do not overlap."""
    from brave_sim.metrics.decisions import balanced_accuracy
    from brave_sim.metrics.episode import independent_decisions

    idx = independent_decisions(np.arange(len(decoded)) / rate_hz, window_s)
    return balanced_accuracy(np.asarray(decoded)[idx], np.asarray(intended)[idx])


def reference_accuracy(fit: dict, quality: float, seed: int = REFERENCE_SEED,
                       seconds: float = REFERENCE_S, independent: bool = False) -> float:
    """The knob's measure: balanced accuracy of the decisions on the reference protocol (every
    decision: the same expected value as the independent ones', `independent=True`, at a
    fraction of the sampling noise)."""
    from brave_sim.metrics.decisions import balanced_accuracy

    intents = reference_intents(fit, seconds, seed)
    decoded = simulate(TemporalParams(fit, quality), intents, np.random.default_rng(seed))
    if independent:
        return independent_balanced_accuracy(decoded, intents, float(fit["decision_rate_hz"]),
                                             float(fit["window_s"]))
    return balanced_accuracy(decoded, intents)


#: the qualities the knob curve is measured at (accuracy between them: linear)
KNOB_QUALITIES = tuple(round(0.05 * k, 2) for k in range(21))


def knob_curve(fit: dict, seconds: float = REFERENCE_S, seed: int = REFERENCE_SEED) -> list:
    """[[quality, reference accuracy], ...] over KNOB_QUALITIES, made non-decreasing (the
    accuracy rises with q; a dip is sampling noise). The fit script stores it with a long
    protocol (fit["knob_curve"]); without one it is measured here."""
    acc = np.maximum.accumulate([reference_accuracy(fit, q, seed, seconds) for q in KNOB_QUALITIES])
    return [[q, round(float(a), 5)] for q, a in zip(KNOB_QUALITIES, acc)]


@functools.lru_cache(maxsize=16)
def _curve_of(fit_json: str) -> tuple:
    fit = json.loads(fit_json)
    return tuple(map(tuple, fit.get("knob_curve") or knob_curve(fit)))


def quality_for_accuracy(fit: dict, accuracy: float) -> float:
    """The quality q whose reference balanced accuracy is `accuracy` (on the knob curve)."""
    if not 0.0 < accuracy < 1.0:
        raise ValueError("accuracy must be in (0, 1)")
    curve = _curve_of(json.dumps(fit, sort_keys=True))
    qs, accs = [c[0] for c in curve], [c[1] for c in curve]
    if accuracy <= accs[0]:
        raise ValueError(f"accuracy {accuracy:g} is not above the fitted model's own "
                         f"({accs[0]:.3f}); the knob only improves it")
    if accuracy >= accs[-1]:
        return qs[-1]
    k = next(i for i, a in enumerate(accs) if a >= accuracy)
    return float(qs[k - 1] + (qs[k] - qs[k - 1]) * (accuracy - accs[k - 1]) / max(accs[k] - accs[k - 1], 1e-12))


def load_fit(path: str | Path | None = None, subject: str = "pooled") -> dict:
    """One subject's fit (or the pooled one) from a fit file (default: the shipped one)."""
    path = Path(path) if path else DEFAULT_FIT
    fits = json.loads(path.read_text())["fits"]
    if subject not in fits:
        raise ValueError(f"{path.name} has no fit {subject!r} (it has {', '.join(sorted(fits))})")
    return fits[subject]


class TemporalDecoderModel:
    """The loop's face of the model: intent in (observe_intent), one label per decide()."""

    def __init__(self, fit: dict, quality: float = 0.0, rng: np.random.Generator | None = None,
                 label: str = "", confidence_right: tuple[float, float] = (0.55, 0.95),
                 confidence_wrong: tuple[float, float] = (0.4, 0.75)):
        self.params = TemporalParams(fit, quality)
        self.rng = rng or np.random.default_rng(0)
        self.state = TemporalState()
        self._ask = Drawn(self.params, self.rng, self.state)
        self.intent = "idle"
        self.confidence_right, self.confidence_wrong = confidence_right, confidence_wrong
        self.name = f"simulated (temporal model{', ' + label if label else ''})"

    @classmethod
    def from_fit(cls, path=None, subject: str = "pooled", accuracy: float | None = None,
                 rng: np.random.Generator | None = None) -> "TemporalDecoderModel":
        fit = load_fit(path, subject)
        quality = 0.0 if accuracy is None else quality_for_accuracy(fit, accuracy)
        shown = (f"fit {subject}, as fitted" if accuracy is None
                 else f"fit {subject}, balanced accuracy {accuracy:g}, quality {quality:.3f}")
        return cls(fit, quality, rng, label=shown)

    def observe_intent(self, label: str, t: float) -> None:
        if label not in CLASSES:
            raise ValueError(f"unknown intent {label!r}")
        self.intent = label

    def push(self, chunk) -> None:
        """The model does not read EEG; kept so the loop treats every decoder alike."""

    def decide(self, t: float) -> Decision:
        label = self.state.step(self.intent, self._ask)
        span = self.confidence_right if label == self.intent else self.confidence_wrong
        top = float(self.rng.uniform(*span))
        split = float(self.rng.random()) * (1.0 - top)
        k = CLASSES.index(label)
        rest = [split, 1.0 - top - split]
        probs = rest[:k] + [top] + rest[k:]
        return Decision(t=float(t), label=label, action=ACTION_OF_CLASS[label], confidence=top,
                        probabilities=dict(zip(CLASSES, probs)))


def latencies_s(decoded, intended, rate_hz: float) -> list[float]:
    """Seconds from each movement intent's start to its first matching decision (followed ones)."""
    out, start, found = [], None, False
    for k, (d, i) in enumerate(zip(decoded, intended)):
        if k == 0 or i != intended[k - 1]:
            start, found = k, False
        if i in MOVES and not found and d == i:
            out.append((k - start) / rate_hz)
            found = True
    return out


def statistics(decoded, intended, rate_hz: float) -> dict:
    """What the model must reproduce: recall per intent, latency, false movements per minute."""
    from brave_sim.metrics.decisions import false_movements_per_min

    decoded, intended = np.asarray(decoded, dtype=object), np.asarray(intended, dtype=object)
    lat = latencies_s(decoded, intended, rate_hz)
    n_moves = sum(1 for k, i in enumerate(intended) if i in MOVES and (k == 0 or intended[k - 1] != i))
    per_min, _, _ = false_movements_per_min(np.arange(len(decoded)) / rate_hz, decoded, intended)
    return {"recall_" + c: float(np.mean(decoded[intended == c] == c)) if np.any(intended == c) else math.nan
            for c in CLASSES} | {
        "mean_latency_s": float(np.mean(lat)) if lat else math.nan,
        "followed_share": len(lat) / n_moves if n_moves else math.nan,
        "false_movements_per_min": per_min}
