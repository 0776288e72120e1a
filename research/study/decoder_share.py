"""Where the joint travel came from: the decoder (K_a·â) or the voice nudges (K_h·H), per gain pair.

From kept episodes (brave sweep --keep-episodes): each decision's step that was not cancelled
(a rejected action's steps are undone, a vetoed one never applied) moves the active joint by
K_a; each applied nudge moves it by K_h (brave_sim.study.hitl_replay replays the loop's rules).
Joint-limit clipping is ignored. Also success within 30 s per cell, for reading with K_a = 0.

    .venv/bin/python -m research.study.decoder_share runs/study/simulated/episodes
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from brave_sim.study.episode import read_events
from brave_sim.study.hitl_replay import replay_steps


def main():
    root = Path(sys.argv[1])
    cells = defaultdict(lambda: {"decoder_rad": [], "voice_rad": [], "success_30s": []})
    for summary_path in sorted(root.rglob("summary.json")):
        s = json.loads(summary_path.read_text())
        events = read_events(summary_path.parent / "events.jsonl")
        steps_a, steps_h = replay_steps(events)
        c = cells[(s["ka"], s["kh"])]
        c["decoder_rad"].append(float(s["ka"]) * float(np.sum(np.abs(steps_a))))
        c["voice_rad"].append(float(s["kh"]) * float(np.sum(np.abs(steps_h))))
        t = s.get("time_to_grasp_s")
        c["success_30s"].append(bool(s.get("success")) and t is not None and t <= 30.0)
    report = {}
    for (ka, kh), c in sorted(cells.items()):
        dec, voice = float(np.sum(c["decoder_rad"])), float(np.sum(c["voice_rad"]))
        report[f"ka={ka},kh={kh}"] = {
            "episodes": len(c["success_30s"]),
            "success_30s": round(float(np.mean(c["success_30s"])), 3),
            "decoder_travel_rad_per_episode": round(dec / len(c["success_30s"]), 3),
            "voice_travel_rad_per_episode": round(voice / len(c["success_30s"]), 3),
            "decoder_share": round(dec / (dec + voice), 3) if dec + voice > 0 else None,
        }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
