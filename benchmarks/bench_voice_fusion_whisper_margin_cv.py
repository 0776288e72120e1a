"""How much does round 7's margin (threshold at <= 1 % instead of <= 2 %) buy? (not a test; non-test data only)

    .venv/bin/python benchmarks/bench_voice_fusion_whisper_margin_cv.py [--resamples 200] [--variants round6 known_other]

Rebuilds fusion_whisper_margin_cv's out-of-fold decisions (68 train+validation speakers and the
validation-noise pool; cached evidence) and prints, per variant:
- a speaker bootstrap of the accuracy difference (variant - round6) at the <= 1 % rule, the
  threshold re-picked in every resample;
- split-half checks of the operating-point rules: the threshold picked on a random half of the
  speakers (<= 1 % or <= 2 % on other speech and on the noise pool), then the false accepts on
  other speech and the accuracy of the other half (about 160 other-speech clips, close to the
  188 of the test speakers): how often the other half stays <= 2 %.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # research/ is not installed


def main() -> int:
    import torch

    from research.voice.fusion_whisper_margin_cv import VARIANTS, build, run_variant
    from research.voice.train_fusion import figures, pick_threshold

    p = argparse.ArgumentParser()
    p.add_argument("--resamples", type=int, default=200)
    p.add_argument("--variants", nargs="+", default=["round6", "known_other"], choices=list(VARIANTS))
    a = p.parse_args()
    torch.set_num_threads(1)
    b = build(1)
    f = np.asarray(b["folders"])
    counted = ~b["old_noise"]
    decided = {}
    for name in dict.fromkeys(["round6"] + a.variants):
        r = run_variant(b, *VARIANTS[name], 1.0, 0.1)
        decided[name] = (r["bw"], np.asarray(r["bp"]))
    spk = np.asarray(b["group"])
    n_s = int((~b["is_pool"]).sum())
    speakers = np.unique(spk[:n_s][counted[:n_s]])
    members = {s: np.flatnonzero((spk == s) & counted) for s in speakers}
    pool_idx = np.flatnonzero(b["is_pool"])

    def acc_at(name, idx, target):
        w, q = decided[name]
        ww = [w[i] for i in idx]
        th = pick_threshold(ww, q[idx], f[idx], target)
        return th, figures(ww, q[idx], f[idx], th)

    rng = np.random.default_rng(0)
    for name in a.variants:
        if name == "round6":
            continue
        d = []
        for _ in range(a.resamples):
            idx = np.concatenate([members[s] for s in rng.choice(speakers, len(speakers))] + [pool_idx])
            d.append(acc_at(name, idx, 0.01)[1]["accuracy"] - acc_at("round6", idx, 0.01)[1]["accuracy"])
        d = np.array(d)
        print(f"speaker bootstrap ({a.resamples}): {name} - round6 at <= 1 %: mean {d.mean():+.3f}, "
              f"5th pct {np.percentile(d, 5):+.3f}, 95th pct {np.percentile(d, 95):+.3f}, P(<= 0) {np.mean(d <= 0):.2f}")
    for name in a.variants:
        for target in (0.01, 0.02):
            held, acc = [], []
            rng = np.random.default_rng(1)
            for _ in range(a.resamples):
                perm = rng.permutation(speakers)
                half = len(perm) // 2
                pick = np.concatenate([members[s] for s in perm[:half]] + [pool_idx])
                other = np.concatenate([members[s] for s in perm[half:]] + [pool_idx])
                th, _ = acc_at(name, pick, target)
                w, q = decided[name]
                fig = figures([w[i] for i in other], q[other], f[other], th)
                held.append(fig["fa_unknown"])
                acc.append(fig["accuracy"])
            held, acc = np.array(held), np.array(acc)
            print(f"split halves ({a.resamples}) {name}, threshold at <= {target:.0%} on one half: other half's "
                  f"false accepts on other speech median {np.median(held):.1%}, 90th pct {np.percentile(held, 90):.1%}, "
                  f"P(<= 2 %) {np.mean(held <= 0.02):.2f}; accuracy median {np.median(acc):.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
