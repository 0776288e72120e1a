"""Where the voice-alone episodes spend their time, from the kept event logs of a sweep.

Per episode: time per user phase (turn, reach, grasp, lift, the hold until success), words said
per phase (nudges, mode words, others), words not heard, nudge reversals per joint, the user
going back to an earlier joint, and the smallest step the controller used. Episodes are split
into fast (grasped within the success limit) and slow (later or never), and the medians of the
two groups printed side by side, so the cost of the slow ones shows. Not a test.

    .venv/bin/python -m research.study.round4.voice_time runs/study/voice_alone_r4/episodes \
        --kh 0.12 [--limit 30] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

PHASES = ("turn", "reach", "grasp", "lift")
NUDGE_WORDS = ("up", "down", "left", "right")
MODE_WORDS = ("base", "elbow", "fingers", "hand", "arm")


def episode_breakdown(folder: Path) -> dict:
    events = [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines()]
    summary = json.loads((folder / "summary.json").read_text())
    t_end = float(summary["sim_time_s"])
    t_grasp = summary.get("time_to_grasp_s")
    out = {"episode": folder.name, "time_to_grasp_s": t_grasp, "success": summary["success"],
           "reason": summary["reason"]}
    # phase boundaries as the user model logs them; a phase may repeat (going back)
    marks = [(0.0, "turn")]
    for e in events:
        if e["event"] == "user_phase_done":
            nxt = PHASES.index(e["phase"]) + 1 if e["phase"] in PHASES else None
            marks.append((e["t"], PHASES[nxt] if nxt is not None and nxt < len(PHASES) else "hold"))
        elif e["event"] == "user_goes_back":
            marks.append((e["t"], e["phase"]))
    stop = t_grasp if t_grasp is not None else t_end
    spent = {p: 0.0 for p in PHASES + ("hold",)}
    for (t0, p), (t1, _) in zip(marks, marks[1:] + [(stop, None)]):
        spent[p] += max(0.0, min(t1, stop) - t0)
    for p, s in spent.items():
        out[f"{p}_s"] = round(s, 2)
    said = [e for e in events if e["event"] == "user_says" and e["t"] < stop]
    for p in PHASES:
        words = [e["word"] for e in said if e.get("phase") == p]
        out[f"{p}_nudges"] = sum(w in NUDGE_WORDS for w in words)
        out[f"{p}_words"] = len(words)
    out["words"] = len(said)
    out["mode_words"] = sum(e["word"] in MODE_WORDS for e in said)
    heard = [e for e in events if e["event"] == "voice" and e["t"] < stop]
    out["not_heard"] = len(said) - len(heard)
    out["misheard"] = sum(1 for e in heard if e.get("word") is None)
    out["mode_switches"] = sum(1 for e in events if e["event"] == "mode" and e["t"] < stop)
    out["goes_back"] = sum(1 for e in events if e["event"] == "user_goes_back" and e["t"] < stop)
    nudges = [e for e in events if e["event"] == "nudge" and e["t"] < stop]
    out["nudges_heard"] = len(nudges)
    out["reversals"] = sum(1 for a, b in zip(nudges, nudges[1:])
                           if np.sign(a["value"]) != np.sign(b["value"]))
    out["step_min"] = min((e["step"] for e in nudges), default=None)
    return out


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("episodes", type=Path)
    p.add_argument("--kh", type=float, default=None, help="only episodes of this K_h")
    p.add_argument("--limit", type=float, default=30.0)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    folders = sorted(d for d in args.episodes.iterdir() if (d / "events.jsonl").exists())
    if args.kh is not None:
        folders = [d for d in folders if f"_kh{args.kh:g}_" in d.name]
    rows = [episode_breakdown(d) for d in folders]
    fast = [r for r in rows if r["success"] and r["time_to_grasp_s"] <= args.limit]
    slow = [r for r in rows if r not in fast]
    keys = [k for k in rows[0] if k not in ("episode", "success", "reason", "time_to_grasp_s")]
    print(f"{len(rows)} episodes: {len(fast)} within {args.limit:g} s, {len(slow)} not")
    print(f"{'median':18s} {'fast':>8s} {'slow':>8s}")
    for k in keys:
        def med(group):
            vals = [r[k] for r in group if r[k] is not None]
            return f"{np.median(vals):8.2f}" if vals else "       -"
        print(f"{k:18s} {med(fast)} {med(slow)}")
    print("slow episodes:")
    for r in slow:
        print(f"  {r['episode']}: {r['reason']} t={r['time_to_grasp_s']} "
              + " ".join(f"{p}={r[p + '_s']:.1f}s/{r[p + '_nudges']}n" for p in PHASES)
              + f" hold={r['hold_s']:.1f}s back={r['goes_back']} notheard={r['not_heard']}"
              f" rev={r['reversals']} modes={r['mode_switches']}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
