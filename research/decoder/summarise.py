"""Markdown tables of every docs/results/*/results.json (for docs/evaluation.md).

Usage: .venv/bin/python -m research.decoder.summarise [RUN...]
       .venv/bin/python -m research.decoder.summarise --paired RUN MODEL_A MODEL_B [--trial]
       .venv/bin/python -m research.decoder.summarise --epochs RUN [MODEL]
(--paired: per-subject window accuracy (--trial: trial-vote accuracy) of two models of one
run (MODEL_B may be OTHER_RUN/MODEL, a run on the same folds, or "chance"), their mean difference, how many subjects each wins, and the Wilcoxon signed-rank p-value
over subjects; --epochs: the epochs early stopping chose in each fold, per deep member)
"""
import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[2] / "docs" / "results"  # the runs' results.json
ORDER = ("ensemble", "lstm", "bplstm", "cnn", "rf", "eegnet", "csp_lda", "ts_lr")


def table(run: Path) -> str:
    r = json.loads((run / "results.json").read_text())
    head = (f"**{run.name}**: protocol {r['protocol']}, {r['n_folds']} folds, {len(r['subjects'])} subject(s), "
            f"{r['n_trials']} trials, {r['n_windows']} windows of {r['window']} samples (step {r['step']}), "
            f"band {r.get('band')}, align {r['align']}, ICA {r.get('arguments', {}).get('ica', False)}, "
            f"model params {r.get('model_params') or 'defaults'}, wall {r.get('wall_seconds')} s")
    rows = ["| model | accuracy | balanced acc. | kappa | trial vote | subject mean ± sd | 1-window p50 ms |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for name in ORDER:
        e = r["models"].get(name)
        if e is None:
            continue
        if not e.get("available", True):
            rows.append(f"| {name} | unavailable: {e['reason']} | | | | | |")
            continue
        lat = (e.get("single_window_latency") or {}).get("p50_ms")
        lat_text = f"{lat:.2f}" if lat is not None else "–"
        rows.append(f"| {name} | {e['accuracy']:.3f} | {e['balanced_accuracy']:.3f} | {e['kappa']:.3f} | "
                    f"{e['trial_accuracy']:.3f} | {e['subject_accuracy_mean']:.3f} ± {e['subject_accuracy_std']:.3f} | "
                    f"{lat_text} |")
    return head + "\n\n" + "\n".join(rows) + "\n"


def sweep_table(run: Path) -> str:
    r = json.loads((run / "results.json").read_text())
    sweep = r.get("sweep")
    if not sweep:
        return ""
    windows = list(next(iter(sweep.values())).keys())
    rows = ["| model | " + " | ".join(f"{int(w) / r['sfreq']:.2f} s" for w in windows) + " |",
            "| --- |" + " --- |" * len(windows)]
    for name, by_w in sweep.items():
        rows.append(f"| {name} | " + " | ".join(f"{by_w[w]['accuracy']:.3f} ({by_w[w]['p50_ms']:.2f} ms)"
                                                for w in windows) + " |")
    return f"Window sweep of {run.name} (accuracy, single-window p50 latency):\n\n" + "\n".join(rows) + "\n"


def paired(run: Path, a: str, b: str, key: str = "per_subject") -> str:
    from scipy.stats import wilcoxon

    sa, sb = _subject_scores(run, a, key), _subject_scores(run, b, key)
    if sb is None:
        sb = {s: 0.5 for s in sa}
    subjects = sorted(sa)
    d = [sa[s] - sb[s] for s in subjects]
    p = wilcoxon([sa[s] for s in subjects], [sb[s] for s in subjects]).pvalue
    wins, losses = sum(x > 0 for x in d), sum(x < 0 for x in d)
    reach = sum(sa[s] >= 0.7 for s in subjects)
    what = "trial-vote accuracy" if key == "per_subject_trial" else "window accuracy"
    return (f"{run.name}: {a} - {b} per subject {sum(d) / len(d):+.4f} ({what}), "
            f"{a} better on {wins}, worse on {losses} of {len(d)} subjects, Wilcoxon p = {p:.3f}; "
            f"{reach} subjects reach >= 0.70 with {a}")


def _subject_scores(run: Path, model: str, key: str):
    """{subject: accuracy} of MODEL in RUN, or of OTHER_RUN/MODEL (the same folds in another
    run); None for "chance" (0.5 for every subject: two classes)."""
    if model == "chance":
        return None
    if "/" in model:
        other, model = model.split("/", 1)
        run = run.parent / other
    return json.loads((run / "results.json").read_text())["models"][model][key]


def chosen_epochs(run: Path, model: str = "ensemble") -> str:
    """Per fold: the best validation epoch / epochs run of each deep member's final fit, and
    the best epochs of its stacking-fold fits (all chosen on training subjects only)."""
    r = json.loads((run / "results.json").read_text())
    lines = [f"{run.name}: epochs chosen by early stopping (final fit best/run; stacking folds best)"]
    for row in r["models"][model]["per_fold"]:
        t = row.get("training") or {}
        parts = []
        for name, rep in (t.get("final") or {}).items():
            oof = [o["best_epoch"] for o in (t.get("out_of_fold") or {}).get(name, [])]
            parts.append(f"{name} {rep['best_epoch']}/{rep['epochs_run']} "
                         f"(val {rep.get('val_by', '-')} x{len(rep.get('val_units', []))}; folds {oof})")
        lines.append(f"  {row['fold'][:40]}: " + "; ".join(parts))
    return "\n".join(lines)


def _run(name: str) -> Path:
    """The run folder `name` under docs/results/, or SystemExit(2) with one sentence."""
    run = HERE / name
    if not (run / "results.json").is_file():
        print(f"summarise: no results.json in {run}", file=sys.stderr)
        raise SystemExit(2)
    return run


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m research.decoder.summarise",
        description="Markdown tables of docs/results/*/results.json (every run, or the RUNs named).")
    parser.add_argument("runs", nargs="*", metavar="RUN", help="run folders under docs/results/")
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--paired", nargs=3, metavar=("RUN", "MODEL_A", "MODEL_B"),
                      help="per-subject accuracy of two models of RUN (MODEL_B may be "
                           "OTHER_RUN/MODEL or chance): mean difference, wins, Wilcoxon p")
    what.add_argument("--epochs", nargs="+", metavar=("RUN", "MODEL"),
                      help="the epochs early stopping chose in each fold (default model ensemble)")
    parser.add_argument("--trial", action="store_true",
                        help="with --paired: trial-vote accuracy instead of window accuracy")
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return _summarise(parser, args)
    except KeyError as exc:
        print(f"summarise: the run has no model {exc}", file=sys.stderr)
        return 2


def _summarise(parser, args) -> int:
    if args.paired:
        run, a, b = args.paired
        print(paired(_run(run), a, b, "per_subject_trial" if args.trial else "per_subject"))
        return 0
    if args.epochs:
        if len(args.epochs) > 2:
            parser.error("--epochs takes RUN and at most one MODEL")
        print(chosen_epochs(_run(args.epochs[0]), *args.epochs[1:]))
        return 0
    runs = [_run(a) for a in args.runs] or sorted(p.parent for p in HERE.glob("*/results.json"))
    for run in runs:
        print(table(run))
        s = sweep_table(run)
        if s:
            print(s)
    return 0


if __name__ == "__main__":
    sys.exit(main())
