"""`brave eval --loop SCENARIO`: what this decoder would do in the arm, as an evaluation protocol.

One cohort bundle is trained on the --train recordings as `brave train` would (the eval's band
and trial start; Euclidean alignment, so that a wearer's calibration can recentre it). For each
test subject:

1. the cohort bundle adapted on its --calibration recordings (brave_sim.decode.transfer_bundle,
   as `brave calibrate --from` does), all but the last when there are two or more;
2. its operating point and its goal-selection rule chosen on its last calibration recording
   (brave_sim.decode.calibration_choices), which the adaptation left out when there are two or
   more (with one, both use it: in-sample, `rule_in_sample` in its row); never on its test
   recordings or an episode;
3. the scenario run for N episodes on fresh seeds by intent-driven replay of its --test
   recordings, and voice alone (K_a = 0) on the same seeds;
4. beside it, the same adapted model's offline bit rates on the test recordings (per cue, i.e.
   per trial, and per window: brave_sim.decode.selection.offline_bits).

results.json's `loop` holds success_rate (pooled over subjects, grasped within the scenario's
timeout), bits_per_min (median over subjects: goal selection's MI over the brain's proposals,
else the MI over the loop's independent decisions), decoder_travel_share (pooled),
offline_bits_per_min (median over subjects, per cue), voice_alone.success_rate and per-subject rows.
"""
from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.metrics.episode import finite_median

#: cues of each movement class a subject's test recordings need for one episode to replay
MIN_CUES_PER_CLASS = 2


def group_by_subject(paths) -> dict[str, list[Path]]:
    from brave_sim.decode.evaluation.datasets import subject_of

    out: dict[str, list[Path]] = defaultdict(list)
    for p in paths:
        out[subject_of(Path(p))].append(Path(p))
    return dict(out)


def check_loop_inputs(scenario, origin: str, cal: dict, test: dict, event_map: dict, read) -> None:
    """One sentence (BraveError, exit 2) before any training: a scenario whose EEG cannot be
    replayed from recordings, a test subject without calibration, or one whose test files hold
    too few cues for one episode."""
    if scenario.eeg.spec.kind != "intent-replay":
        raise BraveError(f"--loop {origin}: its eeg.source is {scenario.eeg.spec.kind!r}; the loop replays the "
                         "test recordings by the user's intent, so it needs an 'intent-replay:...' source.")
    if scenario.decoder.kind != "bundle":
        raise BraveError(f"--loop {origin}: its decoder.kind is {scenario.decoder.kind!r}; the loop runs "
                         "the evaluated decoder, so it needs decoder.kind = 'bundle'.")
    missing = sorted(set(test) - set(cal))
    if missing:
        raise BraveError(f"--loop: test subject {missing[0]} has no --calibration recording to adapt on.")
    moving = sorted({c for c in event_map.values() if c not in ("idle", "rest")})
    for subject, files in sorted(test.items()):
        counts = dict.fromkeys(moving, 0)
        for f in files:
            for label in read(f).annotations.description:
                cls = event_map.get(str(label))
                if cls in counts:
                    counts[cls] += 1
        short = [c for c, n in counts.items() if n < MIN_CUES_PER_CLASS]
        if short:
            raise BraveError(f"--loop: the test recordings of {subject} hold {counts[short[0]]} {short[0]!r} "
                             f"cue(s); an episode replays at least {MIN_CUES_PER_CLASS} of each class.")


def _loop_bits(summaries: list[dict]) -> float:
    """The loop's MI bit rate over a subject's episodes: goal selection's proposals, else the
    independent decisions' confusion (brave_sim.metrics)."""
    from brave_sim.metrics.decisions import pooled_itr
    from brave_sim.metrics.selection import pooled_selection_bits

    goals = [s["goal_selection"] for s in summaries if s.get("goal_selection")]
    if goals:
        return pooled_selection_bits(goals)["bits_per_min"]
    return pooled_itr([s.get("itr_confusion") for s in summaries],
                      [s.get("itr_minutes") for s in summaries])["bits_per_min"]


def _travel(summaries: list[dict]) -> tuple[float, float, float]:
    """Decoder, voice and pose travel (rad) summed over episodes' summaries."""
    return tuple(sum((s.get("travel_rad") or {}).get(k, 0.0) for s in summaries)
                 for k in ("decoder_rad", "voice_rad", "pose_rad"))


def _share(travel) -> float | None:
    """The decoder's share of `travel` (brave_sim.control.travel.decoder_share); None: nothing moved."""
    from brave_sim.control.travel import decoder_share

    share = decoder_share(*travel)
    return None if math.isnan(share) else share


def run_loop_eval(scenario, origin: str, train_files, cal_files, test_files, event_map: dict, *,
                  episodes: int, base_seed: int, out: Path, options, read, log=print) -> dict:
    """The protocol above; `options` a TrainOptions for the cohort bundle, `read(path)` an MNE Raw
    at the bundle's montage and rate. Returns results.json's `loop` block."""
    from brave_sim.decode.calibration_choices import choose_operating_point
    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.decode.operating_point import stream_session
    from brave_sim.decode.selection import offline_bits
    from brave_sim.decode.train import train_bundle
    from brave_sim.decode.transfer_bundle import adapt_bundle
    from brave_sim.loop import run_episode
    from brave_sim.decode.evaluation.datasets import subject_of

    cal, test = group_by_subject(cal_files), group_by_subject(test_files)
    check_loop_inputs(scenario, origin, cal, test, event_map, read)
    out = Path(out) / "loop"
    out.mkdir(parents=True, exist_ok=True)
    log(f"loop: training the cohort bundle on {len(train_files)} recording(s)")
    train_raws = [read(f) for f in train_files]
    _, cohort = train_bundle(train_raws, event_map, out / "cohort_bundle", options.settings(),
                             subjects=[subject_of(Path(f)) for f in train_files], log=lambda *a: None)
    seeds = [base_seed + k for k in range(episodes)]
    rows, per_subject = [], {}
    for subject in sorted(test):
        cal_raws = [read(f) for f in cal[subject]]
        bundle = out / "bundles" / subject
        # two or more calibration recordings: adapt on all but the last, choose the rule on the
        # last (one the adapted model never saw); one: both on it (in-sample, said so)
        adapt_on = cal_raws[:-1] if len(cal_raws) > 1 else cal_raws
        adapt_bundle(cohort, adapt_on, event_map, bundle, subjects=[subject] * len(adapt_on), log=lambda *a: None)
        session = cal_raws[-1]
        # the selection's evidence from the first window wholly past the trial start
        dead = float(options.tmin) + options.window / float(session.info["sfreq"])
        choose_operating_point(bundle, session, 0.05, log=lambda *a: None, chosen_on="calibration recordings",
                               dead_s=dead, imagery_from_s=dead, event_map=event_map)
        decoder = OnlineDecoder.from_bundle(bundle)
        offline = [offline_bits(stream_session(decoder, read(f), event_map=event_map),
                                decoder.window / float(decoder.manifest["sfreq"]))
                   for f in test[subject]]
        per_cue = finite_median(o["per_cue"]["bits_per_min"] for o in offline)
        source = "intent-replay:" + ",".join(str(Path(f).resolve()) for f in test[subject])
        runs = {}
        for label, ka in (("decoder", scenario.control.ka), ("voice_alone", 0.0)):
            sc = scenario.with_overrides(eeg__source=source, decoder__bundle=str(bundle.resolve()),
                                         control__ka=ka)
            runs[label] = [run_episode(sc, seed=s) for s in seeds]
        dec, alone = runs["decoder"], runs["voice_alone"]
        travel = _travel(dec)
        row = {"rule_in_sample": len(cal_raws) == 1,
               "episodes": len(dec), "successes": sum(bool(s["success"]) for s in dec),
               "success_rate": sum(bool(s["success"]) for s in dec) / len(dec),
               "voice_alone_success_rate": sum(bool(s["success"]) for s in alone) / len(alone),
               "bits_per_min": _loop_bits(dec), "offline_bits_per_min": per_cue,
               "offline_bits_per_min_per_window": finite_median(o["per_window"]["bits_per_min"] for o in offline),
               "decoder_travel_share": _share(travel),
               "median_time_to_grasp_s": finite_median(s["time_to_grasp_s"] for s in dec if s["success"]),
               "errors": sum(1 for s in dec + alone if s.get("error"))}
        per_subject[subject] = row
        rows.append((dec, alone, travel))
        log(f"loop {subject}: success {row['successes']}/{row['episodes']} (voice alone "
            f"{row['voice_alone_success_rate']:.0%}), {_fmt(row['bits_per_min'])} bits/min in the loop, "
            f"{_fmt(per_cue)} offline per cue")
    all_dec = [s for dec, _, _ in rows for s in dec]
    all_alone = [s for _, alone, _ in rows for s in alone]
    pooled_travel = [sum(t[k] for *_, t in rows) for k in range(3)]
    loop = {
        "scenario": scenario.name, "episodes_per_subject": episodes, "seeds": seeds,
        "success_rate": sum(bool(s["success"]) for s in all_dec) / len(all_dec) if all_dec else None,
        "bits_per_min": finite_median(r["bits_per_min"] for r in per_subject.values()),
        "offline_bits_per_min": finite_median(r["offline_bits_per_min"] for r in per_subject.values()),
        "decoder_travel_share": _share(pooled_travel),
        "voice_alone": {"success_rate": (sum(bool(s["success"]) for s in all_alone) / len(all_alone)
                                         if all_alone else None)},
        "cohort_bundle": str(cohort), "train_options": options.model_dump(mode="json"),
        "per_subject": per_subject,
    }
    (out / "loop.json").write_text(json.dumps(loop, indent=1))
    return loop


def _fmt(value) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.2f}"
