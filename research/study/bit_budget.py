"""The bit budget of goal selection: where the decoder's bits go between offline and the arm.

For each subject of a goal-selection sweep (control.design = "goal_select"), in bits per minute:

1. offline, per window: independent 1.2 s windows of the calibration session's cues, each
   deciding left vs right alone (the bundle manifest's `selection.offline.per_window`);
2. offline, per cue: the windows of each cue voted (`selection.offline.per_cue`): what an
   offline evaluation reports per trial;
3. accumulated on the calibration session with no rest budget: the best row of the trade-off
   right at least half the time, whatever it fires at rest (what the budget costs is 3 - 4);
4. the selection rule on the calibration session: the row the loop takes at the scenario's
   rest budget (`selection.tradeoff`, brave_sim.decode.selection.pick_rule);
5. in the loop, per minute of selecting: the MI over the brain's proposals (independent
   decisions: the evidence is cleared before each), from the sweep's episodes; a selection
   still open when an episode ended counts its time;
6. in the loop, per minute of the episode: the same bits over the whole time the episodes ran
   (proposal, confirmation, the autonomy's reach and grasp, undos): what the wearer gets.

The waterfall shows the medians over subjects and the drop at each step; budget.json holds
every subject's row. No figure here chooses anything: the rule was fixed on calibration.

    python -m research.study.bit_budget --sweep DIR --scenario FILE [--out DIR/bit_budget]
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

STEPS = (("offline_per_window", "offline, per window"), ("offline_per_cue", "offline, per cue (trial)"),
         ("calibration_unbounded", "accumulated, no rest budget"),
         ("calibration_rule", "selection rule, within the budget"), ("loop_selecting", "loop, per min selecting"),
         ("loop_episode", "loop, per min of episode"))


def subject_budget(manifest: dict, rows: list[dict], budget: float) -> dict:
    """One subject's five figures from its bundle's manifest and its sweep rows (K_a > 0)."""
    from brave_sim.metrics.selection import pooled_selection_bits
    from brave_sim.study.aggregate import goal_row_summary

    sel = manifest.get("selection") or {}
    offline = sel.get("offline") or {}
    from brave_sim.decode.selection import pick_rule

    pick = pick_rule(sel["tradeoff"], budget) if sel.get("tradeoff") else {}
    usable = [r for r in sel.get("tradeoff") or [] if (r.get("accuracy") or 0.0) >= 0.5]
    unbounded = max((r["bits_per_min"] for r in usable), default=0.0)
    loop = pooled_selection_bits([goal_row_summary(r) for r in rows])
    episode_min = sum(float(r["sim_time_s"]) for r in rows) / 60.0
    bits = loop["bits_per_decision"] * loop["n_independent"] if loop["n_independent"] else 0.0
    return {
        "offline_per_window": (offline.get("per_window") or {}).get("bits_per_min"),
        "offline_per_cue": (offline.get("per_cue") or {}).get("bits_per_min"),
        "calibration_unbounded": unbounded,
        "calibration_rule": (pick.get("bits_per_min") if pick.get("within_budget") and
                             (pick.get("accuracy") or 0.0) >= 0.5 else 0.0),
        "loop_selecting": loop["bits_per_min"],
        "loop_episode": bits / episode_min if episode_min > 0 else math.nan,
        "threshold": pick.get("threshold"), "weighting": pick.get("weighting"), "leak": pick.get("leak"),
        "within_budget": pick.get("within_budget"), "calibration_accuracy": pick.get("accuracy"),
        "calibration_seconds_per_decision": pick.get("median_s"),
        "loop_accuracy": loop["accuracy"], "loop_seconds_per_decision": loop["seconds_per_decision"],
        "loop_decisions": loop["n_independent"],
        "loop_bias_bits_per_decision": loop["bias_bits_per_decision"],
        "per_cue_accuracy": (offline.get("per_cue") or {}).get("accuracy"),
        "per_window_accuracy": (offline.get("per_window") or {}).get("accuracy"),
        "episodes": len(rows),
    }


def waterfall(medians: dict, path: Path, title: str) -> None:
    from brave_sim.study.plots import bit_waterfall

    fig = bit_waterfall([(label, medians[key]) for key, label in STEPS], title, "bits / min (median over subjects)")
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)


def main(argv=None) -> int:
    from brave_sim.study.aggregate import _median
    from brave_sim.study.sweep import read_csv
    from brave_sim.study.sweep_file import load_sweep_file

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sweep", type=Path, required=True, help="a `brave sweep` output folder")
    p.add_argument("--scenario", type=Path, required=True, help="the swept scenario file")
    p.add_argument("--out", type=Path)
    args = p.parse_args(argv)
    out = args.out or args.sweep / "bit_budget"
    out.mkdir(parents=True, exist_ok=True)
    scenario, defaults = load_sweep_file(args.scenario)
    rows = [r for r in read_csv(args.sweep / "sweep.csv") if float(r["ka"]) > 0 and r.get("goal_confusion")]
    budget = float(scenario.control.selection_rest_budget)
    overrides = defaults.subject_overrides or []
    table = {}
    for subject in sorted({int(r["subject"]) for r in rows}):
        bundle = overrides[subject]["decoder__bundle"] if overrides else scenario.decoder.bundle
        manifest = json.loads((scenario.resolve(bundle) / "manifest.json").read_text())
        table[str(subject)] = subject_budget(manifest, [r for r in rows if int(r["subject"]) == subject], budget)
    medians = {key: _median(v[key] for v in table.values()) for key, _ in STEPS}
    kept = medians["loop_selecting"] / medians["offline_per_cue"] if medians["offline_per_cue"] else math.nan
    result = {"scenario": scenario.name, "rest_budget_per_min": budget, "medians": medians,
              "loop_keeps_of_offline_per_cue": kept, "subjects": table}
    (out / "budget.json").write_text(json.dumps(result, indent=2, sort_keys=True))
    waterfall(medians, out / "waterfall.png", f"{scenario.name}: where the bits go ({len(table)} subjects)")
    for key, label in STEPS:
        print(f"{label:32s} {medians[key]:7.3f} bits/min (median over {len(table)} subjects)")
    print(f"the loop keeps {100 * kept:.0f}% of the offline per-cue rate")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
