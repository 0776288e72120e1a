"""Pool loop_sessions.py outputs (all decisions pooled, as docs/study.md pools a session) and
bootstrap the issue's figure over episodes (paired: the same subject and seed with and without
adaptation).

    .venv/bin/python -m research.adaptation.loop_summary docs/results/adaptation/loop_old_user.json \
        docs/results/adaptation/loop_old_user_5-9.json
"""
import json
import sys

import numpy as np


def pooled(rows, adapt, key):
    sel = [r for r in rows if r["adapt"] == adapt]
    w = np.array([r["decisions"] for r in sel], float)
    return float((w * np.array([r[key] for r in sel], float)).sum() / w.sum())


def main(paths):
    rows = [r for p in paths for r in json.load(open(p))["rows"]]
    pairs = {}
    for r in rows:
        pairs.setdefault((r["subject"], r["seed"]), {})[r["adapt"]] = r
    keys = sorted(pairs)
    out = {"episodes_per_arm": len(keys),
           "without_hitl_plain": pooled(rows, False, "online_accuracy"),
           "with_hitl_no_adaptation": pooled(rows, False, "accuracy_with_hitl"),
           "without_hitl_adapted": pooled(rows, True, "online_accuracy"),
           "with_hitl_adapted": pooled(rows, True, "accuracy_with_hitl"),
           "rejections_per_episode": {str(a): float(np.mean([r["rejections"] for r in rows if r["adapt"] == a]))
                                      for a in (False, True)}}
    out["gain_hitl_only_points"] = 100 * (out["with_hitl_no_adaptation"] - out["without_hitl_plain"])
    out["gain_hitl_plus_adaptation_points"] = 100 * (out["with_hitl_adapted"] - out["without_hitl_plain"])
    out["gain_within_adapted_run_points"] = 100 * (out["with_hitl_adapted"] - out["without_hitl_adapted"])
    rng = np.random.default_rng(0)
    boot = []
    for _ in range(2000):
        pick = [pairs[keys[i]] for i in rng.integers(0, len(keys), len(keys))]
        rs = [p[a] for p in pick for a in (False, True)]
        boot.append(100 * (pooled(rs, True, "accuracy_with_hitl") - pooled(rs, False, "online_accuracy")))
    out["gain_hitl_plus_adaptation_ci95"] = [float(x) for x in np.percentile(boot, [2.5, 97.5])]
    out["per_subject"] = {}
    for s in sorted({k[0] for k in keys}):
        rs = [r for r in rows if r["subject"] == s]
        out["per_subject"][s] = {"plain": round(pooled(rs, False, "online_accuracy"), 3),
                                 "hitl": round(pooled(rs, False, "accuracy_with_hitl"), 3),
                                 "adapted": round(pooled(rs, True, "online_accuracy"), 3),
                                 "hitl_adapted": round(pooled(rs, True, "accuracy_with_hitl"), 3)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
