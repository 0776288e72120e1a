"""The decoder-quality curve (issue 17): how good must a decoder be before the brain pays?

For each accuracy of the temporal decoder model (decoder.temporal_accuracy; "fitted" = the model
as fitted on the replayed real decoders), `brave sweep` runs a K_a x K_h grid on the pick seeds;
its `best_with_decoder` cell (highest success within 30 s, then shorter median time) is re-run
on fresh seeds, and that run is the curve's point: success within 30 s (Wilson 95% CI), median
time to grasp, the decoder's share of the joint travel, the HITL gain, the loop's balanced
accuracy and false movements per minute. Voice alone (K_a = 0) gets the same treatment once
(its K_h picked on the pick seeds). Every sweep's folder is kept under --runs (a finished one
is reused); the table (markdown + JSON) and the plot go to --out.

    python -m research.study.decoder_quality_curve --workers 2 \
        [--set control__design=...]   # any scenario override, for another control design

The plot can be redrawn from an existing table: --plot-only.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

ACCURACIES = "fitted,0.55,0.6,0.65,0.7,0.75,0.8,0.85,0.9,0.95"
KEYS = ("ka", "kh", "episodes", "success_rate", "ci_low", "ci_high", "median_time_s",
        "decoder_travel_share", "decoder_travel_share_ci_low", "decoder_travel_share_ci_high",
        "hitl_gain_points", "hitl_gain_ci_low", "hitl_gain_ci_high", "balanced_online_accuracy",
        "movement_recall", "false_movements_per_min", "itr_mi_bits_per_min")


def sweep(args, name: str, ka: str, kh: str, seeds: int, base: int, extra: list[str]) -> dict:
    """One `brave sweep` into RUNS/name (reused when its summary.json exists); its summary."""
    out = args.runs / name
    if not (out / "summary.json").is_file():
        cmd = [sys.executable, "-m", "brave_sim.cli", "sweep", str(args.scenario), "--ka", ka,
               "--kh", kh, "--seeds", str(seeds), "--base-seed", str(base), "--out", str(out),
               "--quiet"] + (["--serial"] if args.workers == 0 else
                             ["--workers", str(args.workers)] if args.workers else [])
        for kv in args.settings + extra:
            cmd += ["--set", kv]
        print(" ".join(cmd[1:]), flush=True)
        subprocess.run(cmd, check=True)
        with open(args.runs / "RUNS.log", "a") as log:
            log.write(" ".join(["brave"] + cmd[3:]) + "\n")
    return json.loads((out / "summary.json").read_text())


def cell(summary: dict, ka: float, kh: float) -> dict:
    for c in summary["cells"]:
        if math.isclose(c["ka"], ka) and math.isclose(c["kh"], kh):
            return c
    raise KeyError((ka, kh))


def point(args, label: str, extra: list[str], ka_grid: str) -> dict:
    """Pick on the pick seeds, confirm on the fresh seeds: one row of the table."""
    pick = sweep(args, f"pick_{label}", ka_grid, args.kh, args.pick_seeds, args.pick_base, extra)
    # best_with_decoder: the best cell with K_a > 0 (the overall best when that has K_a > 0)
    best = pick["best"] if ka_grid == "0" else pick.get("best_with_decoder", pick["best"])
    fresh = sweep(args, f"fresh_{label}", f"{best['ka']:g}", f"{best['kh']:g}", args.fresh_seeds,
                  args.fresh_base, extra)
    row = {k: cell(fresh, best["ka"], best["kh"]).get(k) for k in KEYS}
    row.update(label=label, pick_success_rate=best["success_rate"], pick_episodes=best["episodes"],
               decoder=fresh.get("decoder"))
    return row


def reference(label: str, fit_subject: str, fit_file: str | None) -> dict:
    """The knob's own figures at a curve point: quality and reference accuracy."""
    from brave_sim.sim.temporal_decoder import load_fit, quality_for_accuracy

    fit = load_fit(fit_file, fit_subject)
    curve = fit.get("knob_curve") or [[0.0, math.nan]]
    if label == "fitted":
        return {"quality": 0.0, "accuracy": curve[0][1]}
    return {"quality": round(quality_for_accuracy(fit, float(label)), 4), "accuracy": float(label)}


def table_md(rows: list[dict], voice: dict, note: str) -> str:
    def pct(x):
        return "–" if x is None or not math.isfinite(x) else f"{100 * x:.1f}%"

    def num(x, f="{:.2f}"):
        return "–" if x is None or not math.isfinite(x) else f.format(x)

    lines = [note, "",
             "| decoder accuracy (quality q) | best cell K_a, K_h (pick success) | success within 30 s [95% CI] | "
             "median time | decoder share of travel [95% CI] | HITL gain (points) | loop balanced accuracy | "
             "false movements / min rest |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows + [voice]:
        acc = "voice alone (K_a = 0)" if r is voice else (
            f"{r['accuracy']:.3f} as fitted" if r["label"] == "fitted" else f"{r['accuracy']:.2f} (q {r['quality']:.3f})")
        lines.append(
            f"| {acc} | {r['ka']:g}, {r['kh']:g} ({pct(r['pick_success_rate'])} of {r['pick_episodes']}) | "
            f"{pct(r['success_rate'])} [{pct(r['ci_low'])}, {pct(r['ci_high'])}] of {r['episodes']} | "
            f"{num(r['median_time_s'], '{:.1f} s')} | {pct(r['decoder_travel_share'])} "
            f"[{pct(r['decoder_travel_share_ci_low'])}, {pct(r['decoder_travel_share_ci_high'])}] | "
            f"{num(r['hitl_gain_points'], '{:+.1f}')} | {num(r['balanced_online_accuracy'], '{:.3f}')} | "
            f"{num(r['false_movements_per_min'], '{:.2f}')} |")
    return "\n".join(lines) + "\n"


def plot(result: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, voice = result["rows"], result["voice_alone"]
    x = [r["accuracy"] for r in rows]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 7.5), sharex=True)
    succ = [100 * r["success_rate"] for r in rows]
    top.errorbar(x, succ, yerr=[[s - 100 * r["ci_low"] for s, r in zip(succ, rows)],
                                [100 * r["ci_high"] - s for s, r in zip(succ, rows)]],
                 fmt="o-", color="C0", capsize=3, label="decoder + voice, best cell (fresh seeds)")
    top.axhline(100 * voice["success_rate"], color="k", ls="--",
                label=f"voice alone: {100 * voice['success_rate']:.0f}% [{100 * voice['ci_low']:.0f}, "
                      f"{100 * voice['ci_high']:.0f}]")
    top.axhspan(100 * voice["ci_low"], 100 * voice["ci_high"], color="k", alpha=0.08)
    other = result.get("reference_voice")  # voice alone of another run (e.g. another user)
    if other:
        top.axhline(100 * other["success_rate"], color="0.4", ls="-.",
                    label=f"{other['name']}: {100 * other['success_rate']:.0f}% "
                          f"[{100 * other['ci_low']:.0f}, {100 * other['ci_high']:.0f}]")
    top.set_ylabel("success within 30 s (%)")
    top.set_ylim(0, 103)
    share = [100 * (r["decoder_travel_share"] or 0) for r in rows]
    bottom.errorbar(x, share, yerr=[[s - 100 * (r["decoder_travel_share_ci_low"] or 0) for s, r in zip(share, rows)],
                                    [100 * (r["decoder_travel_share_ci_high"] or 0) - s for s, r in zip(share, rows)]],
                    fmt="s-", color="C1", capsize=3, label="decoder's share of the joint travel")
    bottom.axhline(0, color="k", ls="--", label="voice alone: 0")
    bottom.set_ylabel("decoder share of travel (%)")
    bottom.set_xlabel("decoder accuracy (balanced, 3 classes, reference cue protocol)")
    for ax in (top, bottom):  # where the real decoders sit (as fitted)
        for m in result.get("markers", []):
            ax.axvline(m["accuracy"], color=m.get("color", "C3"), ls=":", lw=1.2,
                       label=m["label"] if ax is bottom else None)
        ax.grid(alpha=0.3)
    top.legend(fontsize=8, loc="lower right")
    bottom.legend(fontsize=7, loc="lower right")
    top.set_title("How good must a decoder be before the brain pays?\n"
                  "temporal decoder model (fitted on replayed EEGMMIDB), twin grasp, simulated user",
                  fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=Path("scenarios/curve_temporal.toml"))
    p.add_argument("--accuracies", default=ACCURACIES, help="'fitted' and/or values in (0, 1)")
    p.add_argument("--ka", default="0.01,0.02,0.04")
    p.add_argument("--kh", default="0.12,0.2")
    p.add_argument("--pick-seeds", type=int, default=10)
    p.add_argument("--pick-base", type=int, default=100)
    p.add_argument("--fresh-seeds", type=int, default=30)
    p.add_argument("--fresh-base", type=int, default=5000)
    p.add_argument("--workers", type=int, default=None, help="Ray workers; 0: in this process (--serial)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override for every sweep (e.g. another control design)")
    p.add_argument("--fit-subject", default="pooled")
    p.add_argument("--fit-file", default=None)
    p.add_argument("--runs", type=Path, default=Path("runs/curve/sweeps"))
    p.add_argument("--out", type=Path, default=Path("docs/results/study/decoder_quality_curve"))
    p.add_argument("--markers", type=Path, default=None,
                   help="JSON list of {label, accuracy} marking real decoders on the plot")
    p.add_argument("--reference-voice", nargs=2, metavar=("CURVE_JSON", "NAME"), default=None,
                   help="also draw the voice-alone line of another run's curve.json")
    p.add_argument("--plot-only", action="store_true")
    args = p.parse_args(argv)
    result_file = args.out / "curve.json"
    if not args.plot_only:
        args.runs.mkdir(parents=True, exist_ok=True)
        base = [f"decoder__fit_subject={args.fit_subject}"] + (
            [f"decoder__fit_file={Path(args.fit_file).resolve()}"] if args.fit_file else [])
        rows = []
        for label in [a.strip() for a in args.accuracies.split(",") if a.strip()]:
            extra = base + ([] if label == "fitted" else [f"decoder__temporal_accuracy={label}"])
            row = point(args, f"acc{label}", extra, args.ka)
            row.update(reference(label, args.fit_subject, args.fit_file), label=label)
            rows.append(row)
            print(f"{label}: K_a {row['ka']}, K_h {row['kh']}: success {row['success_rate']:.3f}, "
                  f"share {row['decoder_travel_share']}", flush=True)
        voice = point(args, "voice_alone", base, "0")
        voice.update(label="voice alone", accuracy=None, quality=None)
        result = {"scenario": str(args.scenario), "settings": args.settings, "ka_grid": args.ka,
                  "kh_grid": args.kh, "pick_seeds": [args.pick_base, args.pick_seeds],
                  "fresh_seeds": [args.fresh_base, args.fresh_seeds], "fit_subject": args.fit_subject,
                  "rows": rows, "voice_alone": voice}
        if result_file.is_file():  # keep markers written before
            result["markers"] = json.loads(result_file.read_text()).get("markers", [])
    else:
        result = json.loads(result_file.read_text())
    if args.markers:
        result["markers"] = json.loads(args.markers.read_text())
    if args.reference_voice:
        voice = json.loads(Path(args.reference_voice[0]).read_text())["voice_alone"]
        result["reference_voice"] = dict(voice, name=args.reference_voice[1])
    note = (f"Scenario {result['scenario']} {' '.join(result['settings'])}; grid K_a {result['ka_grid']} x "
            f"K_h {result['kh_grid']} on pick seeds {result['pick_seeds'][0]}.. ({result['pick_seeds'][1]} each), "
            f"best cell on fresh seeds {result['fresh_seeds'][0]}.. ({result['fresh_seeds'][1]} episodes); "
            f"fit {result['fit_subject']}.")
    args.out.mkdir(parents=True, exist_ok=True)
    result_file.write_text(json.dumps(result, indent=1))
    (args.out / "curve.md").write_text(table_md(result["rows"], result["voice_alone"], note))
    plot(result, args.out / "curve.png")
    print((args.out / "curve.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
