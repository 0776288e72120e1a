"""Offline session study of online adaptation from HITL corrections (issue 6).

A cue-based synthetic session of an unseen subject (cohort seed 7, never the bundle's training
cohort 0): imagery blocks of 4 s (left / right, shuffled) with 3-3.5 s of rest between them.
The EEG goes through the loop's own path (the bundle's StreamingFilter, OnlineDecoder with its
ICA matrix, onnxruntime, 15 Hz decisions, threshold 0.45 / hysteresis 0.05 as in the study);
a MODEL of the user's corrections (the same rule and settings as brave_sim.sim.user: it sees
each decision after its 0.35 s reaction delay, says "no" when 3 of the last 4 decisions it saw
were one wrong movement, optionally "yes" when 3 of the last 4 were one right movement, once
per action; words take 0.6 s + 0.3 s gap, are recognised 95% of the time after 300 ms) judges
the decoder's own output; HITLController applies Algorithm 1 and counts the study's cumulative
accuracy (brave_sim.report.hitl_accuracy). The decoder never sees the intent: only the heard
"yes" / "no" reach OnlineDecoder.adapt, with the window of the judged decision.

    nice -n 10 .venv/bin/python -m research.adaptation.offline_session --subjects 0-9 --minutes 5
"""
from __future__ import annotations

import argparse
import copy
import json
import time
from collections import deque

import numpy as np


def intent_schedule(minutes: float, seed: int, sfreq: float):
    from brave_sim.eeg.synthetic import calibration_schedule

    n = int(np.ceil(minutes * 60 / 7.25 / 2)) + 1
    intents, _ = calibration_schedule(n, ("left", "right"), seed, sfreq, trial_s=4.0, rest_s=3.0)
    return intents[: int(minutes * 60 * sfreq)]


class CorrectingUser:
    """A MODEL of the user's yes/no (brave_sim.sim.user's rule, without the arm task)."""

    def __init__(self, rng, confirm: bool, reaction=0.35, lag=1.0, word_s=0.6, gap=0.3,
                 latency=0.3, accuracy=0.95, after=3, memory=4, patience=2.0):
        self.rng, self.confirm = rng, confirm
        self.reaction, self.lag, self.word_s, self.gap, self.latency = reaction, lag, word_s, gap, latency
        self.accuracy, self.after, self.memory, self.patience = accuracy, after, memory, patience
        self.queue: deque = deque()
        self.seen: deque = deque(maxlen=memory)
        self.run_label, self.run_start = "idle", 0.0
        self.busy_until, self.last_word = 0.0, ("", -1e9)
        self.confirmed_run = None
        self.heard: list[tuple[float, str]] = []  # (time heard, "yes"/"no")

    def step(self, t, decided, intent_at):
        self.queue.append((t, decided))
        while self.queue and self.queue[0][0] <= t - self.reaction:
            td, label = self.queue.popleft()
            if label != self.run_label:
                self.run_label, self.run_start = label, td
            wanted = {intent_at(x) for x in np.arange(self.run_start - self.lag, self.run_start + 1e-9, 0.04)}
            self.seen.append((label, wanted))
        moving = ("left", "right")
        wrong = [d for d, w in self.seen if d in moving and d not in w]
        if wrong and wrong.count(wrong[-1]) >= self.after:
            if self._say("no", t):
                self.seen.clear()
            return
        right = [d for d, w in self.seen if d in moving and d in w]
        if (self.confirm and right and right.count(right[-1]) >= self.after
                and self.confirmed_run != (self.run_label, self.run_start)):
            if self._say("yes", t):
                self.confirmed_run = (self.run_label, self.run_start)

    def _say(self, word, t):
        if t < self.busy_until or (self.last_word[0] == word and t - self.last_word[1] < self.patience):
            return False
        done = t + self.word_s
        self.busy_until, self.last_word = done + self.gap, (word, t)
        if self.rng.random() < self.accuracy:  # else dropped or misheard: nothing happens
            self.heard.append((done + self.latency, word))
        return True


#: SessionAdapter settings a variant may name: "session:out+yes" (the first runs, before the
#: defaults changed to the last line's, had l2 4, no balance, no min_each: spelt out here)
PRESETS = {
    "default": {},
    "bp": {"features": "bandpower", "balance": False, "l2": 4.0, "min_each": 0},
    "out": {"features": "output", "l2": 4.0, "balance": False, "min_each": 0},
    "both": {"features": "both", "l2": 4.0, "balance": False, "min_each": 0},
    "out_l2_10": {"features": "output", "l2": 10.0, "balance": False, "min_each": 0},
    "bp_nobias": {"features": "bandpower", "bias": False, "l2": 4.0, "balance": False, "min_each": 0},
    "both_l2_10": {"features": "both", "l2": 10.0, "balance": False, "min_each": 0},
    "gate_bp": {"features": "bandpower", "rule": "gate", "l2": 4.0, "balance": False, "min_each": 0},
    "gate_both": {"features": "both", "rule": "gate", "l2": 4.0, "balance": False, "min_each": 0},
    "gate_out": {"features": "output", "rule": "gate", "l2": 4.0, "balance": False, "min_each": 0},
    "gate_both_l2_1": {"features": "both", "rule": "gate", "l2": 1.0, "balance": False, "min_each": 0},
    "gate_both_t5": {"features": "both", "rule": "gate", "gate_threshold": 0.5, "l2": 4.0, "balance": False, "min_each": 0},
    "gate_both_t3": {"features": "both", "rule": "gate", "gate_threshold": 0.3, "l2": 4.0, "balance": False, "min_each": 0},
    "gate_out_t3": {"features": "output", "rule": "gate", "gate_threshold": 0.3, "l2": 4.0, "balance": False, "min_each": 0},
    "both_l2_30": {"features": "both", "l2": 30.0, "balance": False, "min_each": 0},
    "balance": {"balance": True, "min_labels": 10**9},
    "balance_50": {"balance": True, "balance_strength": 0.5, "min_labels": 10**9},
    "balance_25": {"balance": True, "balance_strength": 0.25, "min_labels": 10**9},
    "balance_both": {"balance": True, "features": "both", "l2": 4.0, "min_each": 0},
    "balance_both_l2_30": {"balance": True, "features": "both", "l2": 30.0, "min_each": 0},
    "balance_gate_out_t3": {"balance": True, "features": "output", "rule": "gate", "gate_threshold": 0.3,
                            "l2": 4.0, "min_each": 0},
}


def parse_variant(variant: str):
    """'session:out+yes' -> ("session", {"features": "output"}, True)."""
    confirm = variant.endswith("+yes")
    name = variant[:-4] if confirm else variant
    name, _, preset = name.partition(":")
    return (None if name == "none" else name), PRESETS.get(preset, {}) if preset else {}, confirm


def run_ends(marks, label, now, n, keep):
    """Where the windows of the judged action end: the latest decision with `label` and up to
    n-1 more of the same unbroken run before it, 3 decisions apart, inside the last `keep`
    samples (what the loop's EEG history holds)."""
    ends, started = [], False
    for lab, end in reversed(marks):
        if now - end > keep:
            break
        if lab == label:
            started = True
            ends.append(end)
        elif started:
            break
    return ends[::3][:n]


def run_session(base, filtered, intents, adaptation, confirm, seed, sfreq=125.0, rate=15.0,
                ka=0.03, session_options=None, run_windows=1):
    from brave_sim.control import HITLController, JointLimits
    from brave_sim.interfaces import Chunk, Command
    from brave_sim.report import hitl_accuracy

    dec = copy.copy(base)
    dec.adaptation = adaptation
    if session_options is not None:
        dec.session_options = dict(session_options)
    if base.meta_W is not None:
        dec.meta_W, dec.meta_b = base.meta_W.copy(), base.meta_b.copy()
    dec.reset()
    ctrl = HITLController(ka, 0.0, JointLimits.default(), None, mode="base")
    user = CorrectingUser(np.random.default_rng(seed), confirm)
    n = filtered.shape[1]
    intent_at = lambda x: intents[min(max(int(x * sfreq), 0), n - 1)]
    marks: list[tuple[str, int]] = []  # (decided label, samples seen when decided)
    decided, wanted, lat, adapted, pending = [], [], [], 0, deque()
    pos = 0
    for k in range(int(n / sfreq * rate)):
        t = k / rate
        upto = min(int(np.floor(t * sfreq)) + 1, n)
        if upto > pos:
            dec.push(Chunk(filtered[:, pos:upto].astype(np.float32), np.arange(pos, upto) / sfreq, {}))
            pos = upto
        while user.heard and user.heard[0][0] <= t:  # a word is heard: HITL + adaptation
            th, word = user.heard.pop(0)
            ev = ctrl.handle(Command("confirm" if word == "yes" else "reject", None, word, 1.0,
                                     t=th, latency_s=user.latency))
            if ev is not None and adaptation is not None:
                label = ev["decoded"]
                for end in run_ends(marks, label, pos, run_windows, int(3 * sfreq)):
                    if end >= dec.window:
                        window = dec.ica_matrix @ filtered[:, end - dec.window:end]
                        adapted += int(dec.adapt(window.astype(np.float32), label,
                                                 accepted=ev["accepted"]))
        t0 = time.perf_counter()
        d = dec.decide(t)
        lat.append(time.perf_counter() - t0)
        if d is None:
            continue
        intent = intent_at(t)
        ctrl.step(d)
        marks.append((d.label, pos))
        decided.append(d.label)
        wanted.append(intent)
        user.step(t, d.label, intent_at)
    decided, wanted = np.asarray(decided), np.asarray(wanted)
    per_min = int(60 * rate)
    hitl = hitl_accuracy(ctrl.outcomes, list(wanted), ka, 0.0)
    return {
        "decoder_accuracy": float(np.mean(decided == wanted)),
        "first_minute": float(np.mean(decided[:per_min] == wanted[:per_min])),
        "last_minute": float(np.mean(decided[-per_min:] == wanted[-per_min:])),
        "accuracy_with_hitl": hitl["accuracy_with_hitl"],
        "movement_recall": float(np.mean(decided[wanted != "idle"] == wanted[wanted != "idle"])),
        "idle_accuracy": float(np.mean(decided[wanted == "idle"] == "idle")),
        "no": sum(1 for c in ctrl.corrections if not c.accepted),
        "yes": sum(1 for c in ctrl.corrections if c.accepted),
        "adaptations": adapted, "decisions": int(len(decided)),
        "decide_ms_p50": float(np.percentile(lat, 50) * 1e3),
        "decide_ms_p99": float(np.percentile(lat, 99) * 1e3),
    }


def main():
    import torch

    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.eeg.filters import StreamingFilter, filter_options
    from brave_sim.eeg.synthetic import EEGGenerator, make_cohort

    torch.set_num_threads(1)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bundle", default="models/default")
    ap.add_argument("--cohort-seed", type=int, default=7)
    ap.add_argument("--subjects", default="0-9")
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--threshold", type=float, default=0.45)
    ap.add_argument("--hysteresis", type=float, default=0.05)
    ap.add_argument("--variants", default="none,session,session+yes,meta+yes")
    ap.add_argument("--session-options", default="{}", help="JSON keyword arguments of SessionAdapter")
    ap.add_argument("--run-windows", type=int, default=1,
                    help="windows of the judged action labelled per correction (1: its latest)")
    ap.add_argument("--out", default=None, help="write the per-subject rows as JSON here")
    args = ap.parse_args()
    base = OnlineDecoder.from_bundle(args.bundle, threshold=args.threshold, hysteresis=args.hysteresis,
                                     session_options=json.loads(args.session_options))
    filt = base.manifest["filters"]
    lo, hi = (int(x) for x in args.subjects.split("-"))
    cohort = make_cohort(hi + 1, args.cohort_seed)
    rows = []
    for s in range(lo, hi + 1):
        sfreq = base.sfreq
        seed = args.cohort_seed * 1000 + s + 900  # a session seed used nowhere else
        intents = intent_schedule(args.minutes, seed, sfreq)
        gen = EEGGenerator(cohort[s], seed=seed, sfreq=sfreq)
        raw = np.concatenate([gen.generate(intents[i:i + 4096]) for i in range(0, intents.size, 4096)], 1)
        sf = StreamingFilter(sfreq, raw.shape[0], **filter_options(filt))
        filtered = sf.process(raw)
        for variant in args.variants.split(","):
            adaptation, options, confirm = parse_variant(variant)
            r = run_session(base, filtered, intents, adaptation, confirm, seed,
                            session_options=options or None, run_windows=args.run_windows)
            r.update(subject=s, variant=variant)
            rows.append(r)
            print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()}),
                  flush=True)
    print("\nmeans over subjects", f"{lo}-{hi}", f"({args.minutes} min sessions)")
    keys = ("decoder_accuracy", "first_minute", "last_minute", "accuracy_with_hitl", "movement_recall",
            "idle_accuracy", "no", "yes", "adaptations", "decide_ms_p50", "decide_ms_p99")
    means = {}
    for variant in args.variants.split(","):
        sel = [r for r in rows if r["variant"] == variant]
        means[variant] = {k: float(np.mean([r[k] for r in sel])) for k in keys}
        print(f"{variant:>14}", " ".join(f"{k}={means[variant][k]:.3f}" for k in keys))
    if "none" in means:
        plain = means["none"]["decoder_accuracy"]
        for variant, m in means.items():
            print(f"{variant:>14} gain (with HITL - plain decoder without HITL): "
                  f"{100 * (m['accuracy_with_hitl'] - plain):+.1f} points; within the run "
                  f"(with HITL - its own decoded accuracy): "
                  f"{100 * (m['accuracy_with_hitl'] - m['decoder_accuracy']):+.1f} points")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"args": vars(args), "rows": rows, "means": means}, f, indent=1)


if __name__ == "__main__":
    main()
