"""Round 7's tables (issue 17 item 5): the fixed cell against voice alone, per subject, and the
49 development EEGMMIDB subjects placed on item 4's decoder-quality curve.

    python -m research.study.round7.table --synthetic docs/results/study/round7/syn_pooled \
        --replay docs/results/study/round7/replay_pooled --best5 docs/results/study/round7/best5_pooled \
        --out docs/results/study/round7/tables.md

(each folder made by research/study/round7/pool.py: the decoder cell and voice alone of one
scenario in one summary).

Every figure comes from saved files: each run's sweep.csv / summary.json, the transfer-calibration
run's per-subject scores (per 4 s trial, calibrated on R04, tested on R08 + R12), the 5-fold
cross-subject run's per-subject window scores (1.2 s, no calibration) and the temporal decoder
model's fits (item 4: the accuracy on the curve's own measure of the five replayed subjects).
The placement of the 49 is a projection through a simulated-decoder curve, not a loop measurement.
"""
from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path

from brave_sim.metrics.episode import wilson_interval
from research.study.round6.table import pooled, rows_of

TRIAL_FILE = Path("docs/results/transfer_calibration/eegmmidb49_folds5_r04.json")
TRIAL_MODEL = "ensemble_recentre_meta"  # the run's primary model, fixed before it ran
WINDOW_FILE = Path("docs/results/eegmmidb49_loso5_window_es/results.json")
WINDOW_MODEL = "ensemble"
FIT_FILE = Path("brave_sim/sim/temporal_decoder_fit.json")
#: the replay bundles' calibration trade-offs (R04 bundle streamed over R08 at 15 Hz), saved
#: from make_replay_operating_points.py's operating_points.json
OP_FILES = sorted(Path("docs/results/study/round7/bundles").glob("*operating_points*.json"))
#: item 4's curve, read at its measured points (docs/study.md, "Decoder-quality curve"): the
#: decoder matches that user's voice alone from 0.85, carries ~30% of the travel at 0.90, and
#: 50% is reached nowhere on the curve (32.5% at 0.95). Fixed in the round-7 rules.
THRESHOLDS = (("pays (matches voice alone)", 0.85), ("carries ~30% of the travel", 0.90),
              ("top of the curve (32.5% of the travel)", 0.95))


def _f(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def pct(x: float, digits: int = 0) -> str:
    return "–" if math.isnan(x) else f"{100 * x:.{digits}f}%"


def cell_line(name: str, folders: list[str], limit: float) -> str:
    """One row per cell: pooled over the folders' sweep.csv, with the summary's honest figures
    (one folder) or the episode means (several)."""
    rows = rows_of(folders)
    out = []
    for c in pooled(rows, limit):
        cell_rows = [r for r in rows if float(r["ka"]) == c["ka"] and float(r["kh"]) == c["kh"]]
        mi = [_f(r["itr_mi_bits_per_min"]) for r in cell_rows]
        mi = [x for x in mi if not math.isnan(x)]
        shares = [_f(r["decoder_travel_share"]) for r in cell_rows]
        shares = [x for x in shares if not math.isnan(x)]
        extra = ""
        if len(folders) == 1 and (Path(folders[0]) / "summary.json").exists():
            s = json.loads((Path(folders[0]) / "summary.json").read_text())
            cell = next(x for x in s["cells"] if x["ka"] == c["ka"] and x["kh"] == c["kh"])
            extra = (f" | {pct(cell['decoder_travel_share'], 1)} [{pct(cell['decoder_travel_share_ci_low'], 1)}, "
                     f"{pct(cell['decoder_travel_share_ci_high'], 1)}] | "
                     f"{cell['itr_mi_bits_per_min']:.2f} [{cell['itr_mi_ci_low']:.2f}, {cell['itr_mi_ci_high']:.2f}]"
                     f" (pooled {cell['itr_mi_pooled_bits_per_min']:.2f}) | "
                     + ("–" if c["ka"] == 0 else f"{cell['hitl_gain_points']:+.1f} [{cell['hitl_gain_ci_low']:+.1f}, "
                        f"{cell['hitl_gain_ci_high']:+.1f}]")
                     + f" | {cell['false_movements_per_min']:.2f} | {_f(cell['balanced_online_accuracy']):.3f} | "
                       f"{_f(cell['movement_recall']):.3f}")
        else:
            extra = (f" | {pct(sum(shares) / len(shares), 1) if shares else '–'} | "
                     f"{(sum(mi) / len(mi)) if mi else math.nan:.2f} | "
                     + ("–" if c["ka"] == 0 else f"{c['hitl']:+.1f}")
                     + f" | {c['fm_per_min']:.2f} | | ")
        out.append(f"| {name} (K_a {c['ka']:g}, K_h {c['kh']:g}) | {c['n']} | "
                   f"{pct(c['success'], 1)} [{pct(c['ci'][0], 1)}, {pct(c['ci'][1], 1)}] | "
                   f"{c['median_s']:.1f} s | {pct(c['share'], 1)}{extra} |")
    return "\n".join(out)


CELL_HEAD = ("| run (cell) | episodes | success within 30 s [Wilson 95%] | median time | decoder share, "
             "pooled | decoder share, episode mean [bootstrap 95%] | MI bit rate, bits/min [95%] | "
             "HITL gain, points [95%] | false movements / min at rest | balanced online accuracy | "
             "movement recall |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")


def _ok(row, limit: float) -> bool:
    return row["success"] in ("True", "true", "1") and _f(row["time_to_grasp_s"]) <= limit


def seed_cluster_interval(folders: list[str], limit: float, ka: float, n_boot: int = 4000) -> tuple:
    """Success within the limit, 95% bootstrap over seeds: the subjects of one seed share its
    voice and user draws (with K_a = 0 every subject of a seed is the same episode), so the
    seed, not the episode, is the independent unit."""
    import numpy as np

    by_seed = defaultdict(list)
    for r in rows_of(folders):
        if float(r["ka"]) == ka:
            by_seed[r["seed"]].append(1.0 if _ok(r, limit) else 0.0)
    groups = [np.array(v) for v in by_seed.values()]
    rng = np.random.default_rng(0)
    stats = []
    for _ in range(n_boot):
        pick = rng.integers(0, len(groups), len(groups))
        stats.append(np.concatenate([groups[i] for i in pick]).mean())
    return len(groups), float(np.quantile(stats, 0.025)), float(np.quantile(stats, 0.975))


def paired(folders: list[str], limit: float) -> str:
    """The same (seed, subject) with and without the decoder: grasps within the limit that only
    one of them made, and McNemar's exact two-sided p."""
    rows = rows_of(folders)
    a = {(r["seed"], r["subject"]): _ok(r, limit) for r in rows if float(r["ka"]) > 0}
    b = {(r["seed"], r["subject"]): _ok(r, limit) for r in rows if float(r["ka"]) == 0}
    both = sorted(set(a) & set(b))
    only_dec = sum(1 for k in both if a[k] and not b[k])
    only_voice = sum(1 for k in both if b[k] and not a[k])
    n = only_dec + only_voice
    k = min(only_dec, only_voice)
    p = min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n) if n else 1.0
    return (f"paired on {len(both)} (seed, subject) pairs: grasped within {limit:g} s only with the decoder "
            f"{only_dec}, only by voice alone {only_voice} (McNemar exact p = {p:.3g})")


def per_subject(folders: list[str], limit: float, names=None) -> str:
    """Per subject: success within the limit and the decoder's share, and voice alone beside."""
    def by_subject(with_decoder: bool):
        groups = defaultdict(list)
        for r in rows_of(folders):
            if (float(r["ka"]) > 0) == with_decoder:
                groups[int(r["subject"])].append(r)
        return groups

    def ok(rs):
        return sum(1 for r in rs if _ok(r, limit))

    dec, alone = by_subject(True), by_subject(False)
    lines = ["| subject | decoder cell: success [Wilson 95%] | decoder share (pooled; episode max) | "
             "median time | voice alone: success | median time | EEG pays? |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for subject in sorted(dec):
        rs = dec[subject]
        k, n = ok(rs), len(rs)
        lo, hi = wilson_interval(k, n)
        d = sum(max(0.0, _f(r["decoder_travel_rad"])) for r in rs)
        tot = d + sum(_f(r["voice_travel_rad"]) + _f(r["pose_travel_rad"]) for r in rs)
        mx = max(_f(r["decoder_travel_share"]) for r in rs)
        times = sorted(_f(r["time_to_grasp_s"]) for r in rs if _f(r["time_to_grasp_s"]) <= limit)
        med = times[len(times) // 2] if times else math.nan
        label = names[subject] if names else str(subject)
        va = alone.get(subject, [])
        if va:
            kv = ok(va)
            vt = sorted(_f(r["time_to_grasp_s"]) for r in va if _f(r["time_to_grasp_s"]) <= limit)
            vmed = vt[len(vt) // 2] if vt else math.nan
            pays = ("yes" if k >= kv and med <= vmed and tot > 0 and d / tot >= 0.3 else
                    "no" if tot == 0 or d / tot < 0.05 else "partly")
            va_txt = f"{kv}/{len(va)} | {vmed:.1f} s"
        else:
            va_txt, pays = "– | –", "(no voice alone)"
        lines.append(f"| {label} | {k}/{n} ({pct(k / n)}) [{pct(lo)}, {pct(hi)}] | "
                     f"{pct(d / tot if tot else math.nan, 1)}; {pct(mx)} | {med:.1f} s | {va_txt} | {pays} |")
    return "\n".join(lines)


def forty_nine() -> str:
    """The 49 development subjects' measured accuracies against the curve's thresholds."""
    trial = json.loads(TRIAL_FILE.read_text())["models"][TRIAL_MODEL]["per_subject"]
    window = json.loads(WINDOW_FILE.read_text())["models"][WINDOW_MODEL]["per_subject"]
    fits = json.loads(FIT_FILE.read_text())["fits"]
    subjects = sorted(trial)
    acc_t = {s: float(trial[s]["accuracy"]) for s in subjects}
    acc_w = {s: float(window[s]) for s in subjects if s in window}
    out = [f"49 development subjects (n = {len(subjects)}): per 4 s trial ({TRIAL_FILE}, {TRIAL_MODEL}, "
           f"30 test trials each), per 1.2 s window ({WINDOW_FILE}, {WINDOW_MODEL}, no calibration).", ""]
    out.append("| threshold on the curve (its x: balanced 3-class accuracy of the 15 Hz decision stream) | "
               "subjects past it, per trial (optimistic placement) | per window (optimistic) | "
               "points to go, per trial: median (best subject) | per window: median (best) |")
    out.append("| --- | --- | --- | --- | --- |")
    for label, x in THRESHOLDS:
        nt = sum(1 for a in acc_t.values() if a >= x)
        nw = sum(1 for a in acc_w.values() if a >= x)
        gt = sorted(max(0.0, x - a) for a in acc_t.values())
        gw = sorted(max(0.0, x - a) for a in acc_w.values())
        out.append(f"| {label}: {x:.2f} | {nt} of {len(acc_t)} | {nw} of {len(acc_w)} | "
                   f"{100 * gt[len(gt) // 2]:.1f} ({100 * gt[0]:.1f}) | {100 * gw[len(gw) // 2]:.1f} ({100 * gw[0]:.1f}) |")
    out.append("| 50% of the travel (item 5's synthetic goal) | not on the curve: 32.5% at 0.95 | | | |")
    out += ["", "Anchor: the five replayed subjects, whose decoders were measured on the curve's own "
            "measure (item 4's fit: R04 bundle streamed on R08 + R12 at the 5% operating point):", "",
            "| subject | per trial (transfer calibration) | per window (cross-subject) | on the curve's x, "
            "measured (R04 bundle, 5% point) | points to 0.85 on the curve's x |", "| --- | --- | --- | --- | --- |"]
    for s in ("S002", "S003", "S004", "S005", "S006"):
        stream = float(fits[s]["knob_curve"][0][1])
        t = f"{acc_t[s]:.3f}" if s in acc_t else "(not among the 49)"
        w = f"{acc_w[s]:.3f}" if s in acc_w else "–"
        out.append(f"| {s} | {t} | {w} | {stream:.3f} | {100 * (0.85 - stream):.1f} |")
    ops = {}
    for f in OP_FILES:
        ops.update(json.loads(f.read_text()))
    if ops:
        out += ["", "On the curve's x from each deployed bundle's own calibration trade-off (R04 bundle "
                "streamed over R08 at its 5% operating point; balanced 3-class accuracy approximated as "
                "(2 x imagery decisions with the cued label + rest decisions that stay still) / 3, left and "
                "right pooled): every subject whose R04 bundle was built in round 7.", "",
                "| subject | per trial (transfer calibration) | imagery decisions following the cue | rest decisions "
                "moving | on the curve's x (approx.) | points to 0.85 | item 4's fit (R08 + R12) |",
                "| --- | --- | --- | --- | --- | --- | --- |"]
        for s_, rec in sorted(ops.items(), key=lambda kv: -acc_t.get(kv[0], 0)):
            pick = rec["picked"]
            x = (2 * float(pick["imagery_recall"]) + 1 - float(pick["rest_false_movement"])) / 3
            fit = f"{float(fits[s_]['knob_curve'][0][1]):.3f}" if s_ in fits else "–"
            out.append(f"| {s_} | {acc_t.get(s_, math.nan):.3f} | {100 * float(pick['imagery_recall']):.1f}% | "
                       f"{100 * float(pick['rest_false_movement']):.1f}% | {x:.3f} | {100 * (0.85 - x):.1f} | {fit} |")
    ranked = sorted(acc_t.items(), key=lambda kv: -kv[1])
    out += ["", "Per subject, per trial (30 test trials each), best first: " + "; ".join(
        f"{s} {a:.2f}" for s, a in ranked)]
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--synthetic", type=Path, help="the pooled synthetic folder (decoder cell + voice alone)")
    p.add_argument("--replay", type=Path, help="the pooled replay folder (S002-S006)")
    p.add_argument("--best5", type=Path, help="the pooled addendum folder (S007, S015, S042, S029, S049)")
    p.add_argument("--limit", type=float, default=30.0)
    p.add_argument("--out", type=Path, help="also write the tables here (markdown)")
    args = p.parse_args(argv)
    runs = [("synthetic cohort", args.synthetic, None),
            ("replay S002-S006", args.replay, ["S002", "S003", "S004", "S005", "S006"]),
            ("replay, the per-trial best five", args.best5, ["S007", "S015", "S042", "S029", "S049"])]
    runs = [r for r in runs if r[1]]
    parts = []
    if runs:
        parts += ["## The cell and voice alone", "", CELL_HEAD]
        parts += [cell_line(name, [str(folder)], args.limit) for name, folder, _ in runs]
        parts.append("")
        for name, folder, _ in runs:
            for ka in sorted({float(r["ka"]) for r in rows_of([folder])}):
                n, lo, hi = seed_cluster_interval([folder], args.limit, ka)
                parts.append(f"- {name}, K_a {ka:g}: success within {args.limit:g} s bootstrapped over its "
                             f"{n} seeds [{100 * lo:.1f}%, {100 * hi:.1f}%]")
            parts.append(f"- {name}: " + paired([folder], args.limit))
    for name, folder, names in runs:
        parts += ["", f"## {name}, per subject (the same seeds)", "", per_subject([folder], args.limit, names)]
    parts += ["", "## The 49 development subjects on the decoder-quality curve (a projection)", "",
              forty_nine()]
    text = "\n".join(parts) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
