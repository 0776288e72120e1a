"""Closed-loop check of online adaptation (issue 6): the same episodes of sweep_synthetic with
`decoder.adapt` off and on (`decoder.adaptation`, default "session"), per subject and seed.

Figures per run, from the loop's own summary.json: online_accuracy (decoded == intent, the
"without HITL" count), accuracy_with_hitl (what the arm finally did, docs/study.md), their
difference within the run, and "with HITL, adapted" minus "without HITL, not adapted" (the
issue's figure: corrections + adaptation against the plain decoder) over the same episodes.

    nice -n 10 .venv/bin/python -m research.adaptation.loop_sessions --subjects 0-3 --seeds 2
"""
from __future__ import annotations

import argparse
import json

import numpy as np


def main():
    import torch

    from brave_sim.loop import run_episode
    from brave_sim.scenario import load_scenario

    torch.set_num_threads(1)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/sweep_synthetic.toml")
    ap.add_argument("--subjects", default="0-3")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--ka", type=float, default=0.04)
    ap.add_argument("--kh", type=float, default=0.08)
    ap.add_argument("--adaptation", default="session")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    base = load_scenario(args.scenario)
    lo, hi = (int(x) for x in args.subjects.split("-"))
    rows = []
    for s in range(lo, hi + 1):
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for adapt in (False, True):
                over = dict(eeg__subject=s, control__ka=args.ka, control__kh=args.kh, decoder__adapt=adapt)
                if adapt:
                    over["decoder__adaptation"] = args.adaptation
                r = run_episode(base, None, seed=seed, **over)
                row = {k: r.get(k) for k in ("online_accuracy", "accuracy_with_hitl", "executed_accuracy",
                                             "rejections", "confirmations", "adaptations", "success",
                                             "time_to_grasp_s", "decisions")}
                row.update(subject=s, seed=seed, adapt=adapt, latency_ms=r["latency_ms"])
                rows.append(row)
                print(json.dumps(row), flush=True)

    def pooled(adapt, key):
        sel = [r for r in rows if r["adapt"] == adapt]
        w = np.asarray([r["decisions"] for r in sel], float)
        return float(np.sum(w * np.asarray([r[key] for r in sel], float)) / w.sum())

    off_plain, off_hitl = pooled(False, "online_accuracy"), pooled(False, "accuracy_with_hitl")
    on_plain, on_hitl = pooled(True, "online_accuracy"), pooled(True, "accuracy_with_hitl")
    summary = {
        "adapt off": {"without_hitl": off_plain, "with_hitl": off_hitl, "gain_points": 100 * (off_hitl - off_plain)},
        "adapt on": {"without_hitl": on_plain, "with_hitl": on_hitl, "gain_points": 100 * (on_hitl - on_plain)},
        "with HITL + adaptation minus plain decoder (points)": 100 * (on_hitl - off_plain),
        "episodes": len(rows) // 2, "adaptation": args.adaptation,
    }
    print(json.dumps(summary, indent=1))
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"args": vars(args), "rows": rows, "summary": summary}, f, indent=1)


if __name__ == "__main__":
    main()
