"""Round 5's ablation: models/default (trained across subjects, no calibration) with each
subject's operating point alone, chosen on the same third calibration session as the calibrated
bundles' (the models_default_tradeoff of make_calibrated_bundles.py's offline_scores.json).
Writes a scenario with per-subject decoder__threshold / decoder__hysteresis overrides.

    .venv/bin/python -m research.study.round5.default_op_scenario \
        --scores docs/results/study/round5/offline_scores_fa0.05.json --rest-false 0.05 \
        --out runs/sweep_synthetic_default_op.toml
    brave sweep runs/sweep_synthetic_default_op.toml --ka 0.01,0.02 --kh 0.12,0.2 --seeds 2 ...
"""
import argparse
import json
from pathlib import Path

from brave_sim.decode.operating_point import pick_threshold

ROOT = Path(__file__).resolve().parents[3]  # the repository


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scores", type=Path, required=True)
    p.add_argument("--rest-false", type=float, default=0.05)
    p.add_argument("--out", type=Path, default=Path("runs/sweep_synthetic_default_op.toml"))
    args = p.parse_args()
    scores = json.loads(args.scores.read_text())
    text = (ROOT / "scenarios" / "sweep_synthetic.toml").read_text()
    text = text.replace('name = "sweep_synthetic"', 'name = "sweep_synthetic_default_op"')
    if args.out.resolve().parent != (ROOT / "scenarios").resolve() and \
            args.out.resolve().parent.parent != ROOT:
        raise SystemExit("--out must sit one folder below the repository (its paths are ../...).")
    for k in range(len(scores)):
        pick = pick_threshold(scores[f"s{k}"]["operating_point"]["models_default_tradeoff"],
                              args.rest_false)
        print(f"subject {k}: threshold {pick['threshold']} (rest moves {pick['rest_false_movement']}, "
              f"imagery followed {pick['imagery_recall']})")
        text += (f"\n[[sweep.subject_overrides]]\ndecoder__threshold = {pick['threshold']}\n"
                 f"decoder__hysteresis = {pick['hysteresis']}\n")
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
