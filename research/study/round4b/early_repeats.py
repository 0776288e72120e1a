"""Count the fine nudges said before the user's previous nudge could be seen landed, from kept
event logs (round 4b's diagnosis of the slow voice-alone turns). Not a test.

A nudge word counts as an early repeat when the previous nudge word was the same, was heard
(its `nudge` event came), the new word starts before that nudge was applied + the servo's
0.5 s step + the user's 0.35 s reaction, and the joint as the user could see it then (0.35 s
earlier) was within the 0.12 rad nudge zone of its target (fine travel, not coarse pipelining).

    .venv/bin/python -m research.study.round4b.early_repeats runs/study/voice_alone_r4_landing/episodes
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

NUDGES = ("up", "down", "left", "right")
KEY = {"turn": ("base", 0), "reach": ("elbow_reach", 1), "lift": ("elbow_lift", 1)}
SETTLE_S, REACTION_S, ZONE = 0.5, 0.35, 0.12


def early_repeats(events: list[dict]) -> tuple[int, int]:
    plan = events[0]["plan"]
    arm = [e for e in events if e["event"] == "arm"]
    heard = [e["t"] for e in events if e["event"] == "nudge"]

    def seen(t):
        last = arm[0]
        for a in arm:
            if a["t"] > t:
                break
            last = a
        return last["positions"]

    said = [e for e in events if e["event"] == "user_says" and e["word"] in NUDGES]
    early = 0
    for prev, cur in zip(said, said[1:]):
        if prev["word"] != cur["word"] or cur.get("phase") not in KEY:
            continue
        applied = [t for t in heard if prev["t"] < t <= cur["t"]]
        if not applied or cur["t"] >= applied[0] + SETTLE_S + REACTION_S:
            continue
        key, j = KEY[cur["phase"]]
        if abs(plan[key] - seen(cur["t"] - REACTION_S)[j]) <= ZONE:
            early += 1
    return early, len(said)


def main() -> int:
    totals = defaultdict(lambda: [0, 0, 0])
    for d in sorted(Path(sys.argv[1]).iterdir()):
        if not (d / "events.jsonl").exists():
            continue
        events = [json.loads(line) for line in (d / "events.jsonl").read_text().splitlines()]
        kh = d.name.split("_kh")[1].split("_")[0]
        e, n = early_repeats(events)
        totals[kh][0] += e
        totals[kh][1] += n
        totals[kh][2] += e > 0
    for kh, (e, n, eps) in sorted(totals.items(), key=lambda x: float(x[0])):
        print(f"K_h {kh}: {e} early fine repeats of {n} nudge words, in {eps} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
