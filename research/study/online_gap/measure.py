"""Online accuracy of the real decoder in the loop, per user/decoder setting, on fixed seeds.

    nice -n 10 .venv/bin/python -m research.study.online_gap.measure --subjects 0-3
Prints one line per setting: online accuracy (label == intent), accuracy on decisions made while
the user imagined a movement, accuracy with HITL, rejections, successes (within 60 s).
"""
import argparse
import json

import numpy as np
import torch

from brave_sim.loop import run_episode
from brave_sim.scenario import load_scenario

OLD_USER = dict(user__reject_after=4, user__reject_memory=8, user__min_imagery_s=0.0,
                user__decoder_lag_s=0.3)  # the simulated user before this change
BUNDLE_DEFAULT = dict(decoder__threshold=0.5, decoder__hysteresis=0.1)  # models/default's own
SETTINGS = {
    "before: bundle's 0.5/0.1, imagery as long as the travel, 'no' after 4 of 8":
        dict(OLD_USER, **BUNDLE_DEFAULT),
    "threshold 0.45/0.05":
        dict(OLD_USER, decoder__threshold=0.45, decoder__hysteresis=0.05),
    "threshold 0.45/0.05, imagery >= 3 s":
        dict(OLD_USER, decoder__threshold=0.45, decoder__hysteresis=0.05, user__min_imagery_s=3.0,
             user__decoder_lag_s=1.0),
    "after: the scenario as shipped (+ 'no' after 3 of 4, whole action cancelled)": {},
    "after, threshold 0.40/0.03":
        dict(decoder__threshold=0.40, decoder__hysteresis=0.03),
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="scenarios/sweep_synthetic.toml")
    ap.add_argument("--subjects", default="0-3")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ka", type=float, default=0.04)
    ap.add_argument("--kh", type=float, default=0.08)
    ap.add_argument("--only", nargs="*", help="run the settings whose name contains one of these")
    args = ap.parse_args()
    torch.set_num_threads(1)
    lo, hi = (int(x) for x in args.subjects.split("-"))
    base = load_scenario(args.scenario)
    out = {}
    ap_only = [k for k in SETTINGS if not args.only or any(o in k for o in args.only)]
    for name in ap_only:
        over = SETTINGS[name]
        rows = []
        for subject in range(lo, hi + 1):
            sc = base.with_overrides(eeg__subject=subject, control__ka=args.ka,
                                     control__kh=args.kh, **over)
            s = run_episode(sc, out_dir=None, seed=args.seed)
            rows.append(s)
        acc = np.mean([r["online_accuracy"] for r in rows])
        hitl = np.mean([r["accuracy_with_hitl"] for r in rows])
        by = {}
        for r in rows:
            for k, v in r["online_accuracy_by_intent"].items():
                h, n = by.get(k, (0.0, 0))
                by[k] = (h + v["accuracy"] * v["decisions"], n + v["decisions"])
        moving = [by.get(k, (0, 0)) for k in ("left", "right")]
        n_move = sum(n for _, n in moving)
        out[name] = dict(online_accuracy=round(float(acc), 3),
                         moving_accuracy=round(sum(h for h, _ in moving) / max(n_move, 1), 3),
                         moving_share=round(n_move / sum(n for _, n in by.values()), 3),
                         idle_accuracy=round(by.get("idle", (0, 1))[0] / max(by.get("idle", (0, 1))[1], 1), 3), accuracy_with_hitl=round(float(hitl), 3),
                         rejections=int(sum(r["rejections"] for r in rows)),
                         successes=int(sum(r["success"] for r in rows)), episodes=len(rows))
        print(name, json.dumps(out[name]), flush=True)


if __name__ == "__main__":
    main()
