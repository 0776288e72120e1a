"""Fitting the temporal decoder model (temporal_decoder.py) on a real decoder's decisions.

Walks the model's own state machine over each (intended, decoded) label sequence and counts,
per hazard and age, how often it was at risk and how often it fired; a hazard is then
events / at-risk in bins of a few decisions, as far as enough decisions were at risk, and one
pooled value beyond (the tail). Pooling subjects is summing their counts.
"""
from __future__ import annotations

import numpy as np

from brave_sim.sim.temporal_decoder import HAZARDS, MOVES, TemporalState, _other, statistics

#: when a hazard was never at risk: a decoder that never follows, and ends a run at once
EMPTY = {"refollow": 0.0, "release": 1.0, "spurious_break": 1.0,
         "follow_break": 1.0, "rest_onset": 0.0, "wrong_onset": 0.0, "false_left": 0.5}


def count(intended, decoded) -> dict:
    """{hazard: {age: [fired, at risk]}} of one sequence, walked through the model's states."""
    counts: dict = {}
    state = TemporalState()
    for intent, nxt in zip(intended, decoded):
        intent, nxt = str(intent), str(nxt)

        def ask(name, age, intent=intent, nxt=nxt):
            if name in ("follow_break", "release", "spurious_break"):
                fired = nxt != state.label
            elif name in ("onset", "refollow"):
                fired = nxt == intent
            elif name == "wrong_onset":
                fired = nxt == _other(intent)
            elif name == "rest_onset":
                fired = nxt != "idle"
            else:  # false_left
                fired = nxt == "left"
            cell = counts.setdefault(name, {}).setdefault(int(age), [0, 0])
            cell[0] += int(fired)
            cell[1] += 1
            return fired

        out = state.step(intent, ask)
        if out != nxt:  # every transition of a 3-label decoder is one the model can make
            raise AssertionError(f"model walk gave {out}, decoder said {nxt}")
    return counts


def merge(*counts: dict) -> dict:
    """Counts of several sequences (or subjects) as one."""
    out: dict = {}
    for c in counts:
        for name, ages in c.items():
            for age, (fired, n) in ages.items():
                cell = out.setdefault(name, {}).setdefault(int(age), [0, 0])
                cell[0] += fired
                cell[1] += n
    return out


def hazard(ages: dict | None, default: float, bin_decisions: int = 3, min_at_risk: int = 8,
           constant: bool = False) -> dict:
    """Per-decision hazard by age, binned, while each bin has `min_at_risk`; then the tail
    (`constant`: the tail alone, one value for every age)."""
    ages = {int(a): v for a, v in (ages or {}).items()}
    fired_total = sum(v[0] for v in ages.values())
    n_total = sum(v[1] for v in ages.values())
    per_decision: list[float] = []
    top = max(ages) + 1 if ages and not constant else 0
    start = 0
    while start < top:
        cells = [ages.get(a, [0, 0]) for a in range(start, start + bin_decisions)]
        fired, n = sum(c[0] for c in cells), sum(c[1] for c in cells)
        if n < min_at_risk:
            break
        per_decision += [fired / n] * bin_decisions
        start += bin_decisions
    rest = [v for a, v in ages.items() if a >= start]
    fired, n = sum(v[0] for v in rest), sum(v[1] for v in rest)
    tail = fired / n if n else (per_decision[-1] if per_decision else default)
    return {"per_decision": [round(h, 5) for h in per_decision], "tail": round(tail, 5),
            "fired": int(fired_total), "at_risk": int(n_total)}


def _followed(intended, decoded, side: str) -> int:
    """Intents of `side` that the decoder followed at some decision while they lasted."""
    n, hit = 0, False
    for k, (i, d) in enumerate(zip(intended, decoded)):
        if k == 0 or intended[k - 1] != i:
            n, hit = n + int(hit), False
        hit = hit or (i == side and d == side)
    return n + int(hit)


def _already_followed(intended, decoded) -> int:
    """Movement intents whose first decision already decoded them (a run going on)."""
    return sum(1 for k in range(1, len(intended)) if intended[k] in MOVES
               and intended[k - 1] != intended[k] and decoded[k - 1] == intended[k])


def segments(intended) -> list[tuple[str, int]]:
    """(label, decisions) of each run of one intent."""
    out: list[list] = []
    for label in intended:
        if out and out[-1][0] == label:
            out[-1][1] += 1
        else:
            out.append([str(label), 1])
    return [tuple(s) for s in out]


#: fewer decisions at risk than this (or latencies than MIN_LATENCIES): the prior's estimate
MIN_AT_RISK, MIN_LATENCIES = 8, 5


def fit(sequences, rate_hz: float, window_s: float, prior: dict | None = None, **about) -> dict:
    """The model's parameters from [(intended, decoded), ...] decided at `rate_hz`.

    `prior` (e.g. the fit pooled over subjects) stands in for a hazard this data puts too few
    decisions at risk of, and for the latencies when too few intents were followed; what was
    borrowed is listed under `borrowed`."""
    counts = merge(*(count(i, d) for i, d in sequences))
    hazards = {name: hazard(counts.get(name), EMPTY[name]) for name in HAZARDS}
    for name in ("rest_onset", "wrong_onset"):  # constant per decision
        hazards[name] = hazard(counts.get(name), EMPTY[name], constant=True)
    borrowed = []
    if prior is not None:
        for name, h in hazards.items():
            if h["at_risk"] < MIN_AT_RISK:
                hazards[name] = dict(prior["hazards"][name], own_at_risk=h["at_risk"])
                borrowed.append(name)
    left = counts.get("false_left", {}).get(0, [0, 0])
    # latency: the age of each onset that fired; an intent met by a run already going: 0
    latency = [age for age, (fired, _) in sorted(counts.get("onset", {}).items()) for _ in range(fired)]
    latency += [0] * sum(already for already in (_already_followed(i, d) for i, d in sequences))
    segs = [s for i, _ in sequences for s in segments(i)]
    rest = [n for label, n in segs if label == "idle"]
    imagery = [n for label, n in segs if label in MOVES]
    stats = statistics(np.concatenate([np.asarray(d, dtype=object) for _, d in sequences]),
                       np.concatenate([np.asarray(i, dtype=object) for i, _ in sequences]), rate_hz)
    n_moves = sum(1 for label, _ in segs if label in MOVES)
    follow_share = {}
    for m in MOVES:  # the decoder follows one side more often than the other
        n = sum(1 for label, _ in segs if label == m)
        followed = sum(_followed(i, d, m) for i, d in sequences)
        follow_share[m] = round(followed / n, 4) if n else 0.0
    if prior is not None and len(latency) < MIN_LATENCIES:
        latency = list(prior["latency_decisions"])
        borrowed.append("latency_decisions")
    return dict(about, decision_rate_hz=float(rate_hz), window_s=float(window_s), hazards=hazards,
                follow_share=follow_share, borrowed=borrowed,
                latency_decisions=latency, movement_intents=n_moves,
                false_left_share=round(left[0] / left[1], 4) if left[1] else 0.5,
                reference_protocol={"rest_s": round(float(np.median(rest)) / rate_hz, 3) if rest else 4.0,
                                    "imagery_s": round(float(np.median(imagery)) / rate_hz, 3) if imagery else 4.0},
                decisions=int(sum(len(i) for i, _ in sequences)), measured=stats)
