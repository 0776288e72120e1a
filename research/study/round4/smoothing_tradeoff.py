"""Evidence accumulation (decoder.smoothing_s) against the threshold, measured cheaply in the loop.

Runs research/study/online_gap/measure.py (the same episodes, user and figures: movement
recall = `moving_accuracy`, the share of decisions made while the user imagined a movement that
decoded it; `idle_accuracy`, the share of decisions at rest that stayed idle) for every
smoothing window x threshold given, the scenario's hysteresis (0.05) kept. Not a test.

    nice -n 10 .venv/bin/python -m research.study.round4.smoothing_tradeoff --subjects 0-3 \
        --smoothing 0,0.5,1,2 --thresholds 0.45,0.5,0.55 --extra user__coarse_by_voice=false
"""
import argparse
import sys

from research.study.online_gap import measure


def measure_value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--smoothing", default="0,0.5,1,2")
    ap.add_argument("--thresholds", default="0.45,0.5,0.55")
    ap.add_argument("--kind", default="boxcar")
    ap.add_argument("--extra", action="append", default=[],
                    help="KEY=VALUE added to every setting, e.g. user__coarse_by_voice=false (the "
                         "shipped user travels by voice at K_h 0.08 and never imagines)")
    args, rest = ap.parse_known_args()
    extra = {k: measure_value(v) for k, v in (kv.split("=", 1) for kv in args.extra)}
    measure.SETTINGS = {
        f"smoothing {s} s ({args.kind}), threshold {th}/0.05":
            dict(decoder__smoothing_s=float(s), decoder__smoothing_kind=args.kind,
                 decoder__threshold=float(th), decoder__hysteresis=0.05, **extra)
        for s in args.smoothing.split(",") for th in args.thresholds.split(",")}
    sys.argv = [sys.argv[0]] + rest
    measure.main()


if __name__ == "__main__":
    main()
