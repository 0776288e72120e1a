"""What the HITL gain is made of: decisions that carried a voice nudge vs the corrections alone.

The loop's HITL count (hitl_gain.py) scores a decision with a nudge applied by the nudge's
direction. Here the same replay (brave_sim.study.hitl_replay, the loop's rules) splits the
pooled gain, per gain pair, into
  - from_nudged_decisions: decisions with a nudge applied (H != 0), right with HITL minus right
    without;
  - from_corrections: decisions without a nudge, where only a "no" (the whole action undone)
    or a veto can change the outcome (a cancelled wrong step counts as right only when the user
    wanted rest): the goal's "HITL corrections lift the cumulative accuracy".
The two add up to the pooled gain (points of all decisions); CIs are bootstrap 95% over episodes.
At K_a = 0 nothing decoded ever moves the arm, so every rest decision is "right with HITL" and
from_corrections measures only the decoder's false movements, not corrections: read it at K_a > 0.

    .venv/bin/python -m research.study.hitl_split runs/study/synthetic_best_embed/episodes
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from brave_sim.study.episode import read_events
from brave_sim.study.hitl_replay import replay_decisions, replay_steps

# per episode: decisions, nudged, nudged right with / without HITL, others right with / without
N, NUDGED, NW, NWO, RW, RWO = range(6)


def _points(rows: np.ndarray) -> tuple[float, float, float]:
    n = rows[:, N].sum()
    nudge = 100 * (rows[:, NW].sum() - rows[:, NWO].sum()) / n
    corr = 100 * (rows[:, RW].sum() - rows[:, RWO].sum()) / n
    return nudge + corr, nudge, corr


def main():
    root = Path(sys.argv[1])
    cells = defaultdict(list)
    for summary_path in sorted(root.rglob("summary.json")):
        s = json.loads(summary_path.read_text())
        events = read_events(summary_path.parent / "events.jsonl")
        out = replay_decisions(events, float(s["ka"]), float(s["kh"]))
        if not len(out):
            continue
        _, steps_h = replay_steps(events)
        nudged = np.asarray(steps_h, float) != 0
        with_h, without = out.correct_with_hitl.astype(bool), out.correct_without_hitl.astype(bool)
        cells[(float(s["ka"]), float(s["kh"]))].append(
            [len(out), nudged.sum(), with_h[nudged].sum(), without[nudged].sum(),
             with_h[~nudged].sum(), without[~nudged].sum()])
    rng = np.random.default_rng(0)
    report = {}
    for (ka, kh), eps in sorted(cells.items()):
        rows = np.asarray(eps, float)
        total, nudge, corr = _points(rows)
        boots = np.asarray([_points(rows[rng.integers(0, len(rows), len(rows))]) for _ in range(2000)])
        ci = lambda k: [round(float(np.percentile(boots[:, k], 2.5)), 1),
                        round(float(np.percentile(boots[:, k], 97.5)), 1)]
        report[f"ka={ka},kh={kh}"] = {
            "episodes": len(rows),
            "decisions": int(rows[:, N].sum()),
            "nudged_decisions_share": round(float(rows[:, NUDGED].sum() / rows[:, N].sum()), 3),
            "gain_points": round(total, 1), "gain_ci95": ci(0),
            "from_nudged_decisions": round(nudge, 1), "from_nudged_ci95": ci(1),
            "from_corrections": round(corr, 1), "from_corrections_ci95": ci(2),
        }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
