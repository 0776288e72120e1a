"""The wearer's session, one function per step: signal check, calibration, training, operating
point, voice enrolment, a run on the twin or the arm, and the report.

Each step takes the SessionFolder and the session's options (`SessionOptions`, stored in
session.json at `brave session new`), writes only under its own folder and ends with one line
in session.json: "done" with what it made, or "failed" with the one-sentence reason (the
BraveError, re-raised so the command exits non-zero). Whatever a failed step recorded stays in
its folder. A step that needs an earlier one says which command to run first.
"""
from __future__ import annotations

from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.session.folder import STEPS, SessionFolder
from brave_sim.session.options import SessionOptions

#: the classes cued when the session trains from scratch (the loop's three)
SCRATCH_CLASSES = ("left", "right", "idle")
FLOW = STEPS + ("report",)


# ---------------------------------------------------------------- helpers
def _step(folder: SessionFolder, step: str, work, log=print) -> dict:
    """Run `work()` -> (outputs, summary); record the line, "failed" with the sentence on error."""
    try:
        outputs, summary = work()
    except BraveError as exc:
        folder.record_step(step, "failed", outputs=_existing(folder.step_dir(step, make=False)),
                           summary={"reason": str(exc)})
        raise
    line = folder.record_step(step, outputs=outputs, summary=summary)
    log(f"session {folder.name}: {step} done ({_brief(summary)})")
    return line


def _existing(d: Path) -> dict:
    """A failed step's outputs: its folder, when it wrote anything (kept for the record)."""
    return {"kept": d} if d.is_dir() and any(d.iterdir()) else {}


def _brief(summary: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in summary.items() if not isinstance(v, (dict, list)))


def need(folder: SessionFolder, step: str, before: str) -> None:
    """`before` cannot run until `step` is done: say which command to run."""
    if not folder.done(step):
        raise BraveError(f"the {before} step needs the {step} step first: run "
                         f"`brave session {step} {folder.name}`.")


def probe_source(spec: str, seed: int = 0, subject: int = 0):
    """Open the source briefly for its montage: (channel names, rate)."""
    from brave_sim.clock import SimClock, WallClock
    from brave_sim.eeg import make_source
    from brave_sim.eeg.spec import SourceSpec

    simulated = SourceSpec.parse(spec).kind == "synthetic"
    source = make_source(spec, SimClock() if simulated else WallClock(), seed=seed, subject=subject)
    try:
        return list(source.info.ch_names), float(source.info.sfreq)
    finally:
        source.close()


class MontageGuard:
    """A CalibrationObserver that stops a recording whose source is not the session's montage."""

    def __init__(self, folder: SessionFolder, what: str):
        self.folder, self.what = folder, what

    def on_start(self, *, ch_names, sfreq, **_):
        self.folder.check_montage(ch_names, sfreq, self.what)


def cohort_fits(folder: SessionFolder, opts: SessionOptions) -> dict | None:
    """The cohort bundle's manifest when the session's montage and rate are its own, else None."""
    from brave_sim.decode.bundle import verify_bundle

    if opts.cohort_bundle is None:
        return None
    manifest = verify_bundle(opts.cohort_bundle)
    same = ([str(c) for c in manifest.get("ch_names") or []] == folder.ch_names
            and abs(float(manifest["sfreq"]) - folder.sfreq) < 1e-6)
    return manifest if same else None


#: seconds a cue needs beyond the cohort's first window: a cue's annotation can end a little
#: before --trial-s (the cue display's own timing), and a window must fit wholly inside it
CUE_SPARE_S = 0.3


def check_trial_length(cohort: dict | None, classes, opts: SessionOptions) -> None:
    """One sentence (before any recording) when the cue is too short for the cohort bundle the
    session will adapt (`cohort`: its manifest where it fits, and `classes` are its own, as the
    train step adapts it): it decodes from its `tmin` after the cue, in `window`-sample windows."""
    if cohort is None or sorted(cohort["classes"]) != sorted(classes):
        return  # no cohort to adapt: the decoder is trained from scratch on what is recorded
    tmin, window_s = float(cohort.get("tmin") or 0.0), int(cohort["window"]) / float(cohort["sfreq"])
    need = round(tmin + window_s + CUE_SPARE_S, 2)
    if opts.trial_s + 1e-9 < need:
        raise BraveError(f"--trial-s {opts.trial_s:g} is too short for the cohort bundle "
                         f"{opts.cohort_bundle.name}, which decodes from {tmin:g} s after the cue in "
                         f"{window_s:g} s windows: cue at least {need:g} s (or train from scratch with "
                         "--cohort none).")


def session_classes(opts: SessionOptions, cohort: dict | None) -> tuple[str, ...]:
    """The classes to cue: --classes, else the cohort's (`cohort`: its manifest where it fits, see
    `cohort_fits`), else left/right/idle."""
    if opts.classes:
        classes = tuple(c.strip() for c in opts.classes.split(",") if c.strip())
        if len(classes) < 2 or len(set(classes)) != len(classes):
            raise BraveError(f"--classes {opts.classes!r} must name at least two different classes.")
        return classes
    return tuple(cohort["classes"]) if cohort else SCRATCH_CLASSES


def _record(folder: SessionFolder, step: str, opts: SessionOptions, n_trials: int, seed: int,
            classes, log, progress=None):
    """A cue session written to disk as it arrives (step_dir/stream), saved as raw.fif."""
    from brave_sim.session.calibration import record_calibration
    from brave_sim.session.cues import CUE_KINDS, calibration_cues, needs_wall_clock
    from brave_sim.session.recorder import StreamRecorder, save_fif

    if opts.cues not in CUE_KINDS:
        raise BraveError(f"--cues {opts.cues!r} is not one of {', '.join(CUE_KINDS)}.")
    out = folder.step_dir(step)
    recorder = StreamRecorder(out)
    try:
        with calibration_cues(opts.cues, opts.lsl_markers, log=log,
                              wait_s=opts.cue_wait_s) as cues:
            raw = record_calibration(
                folder.meta["source"], n_trials, seed=seed, trial_s=opts.trial_s,
                rest_s=opts.rest_s, subject=opts.subject, classes=tuple(classes),
                progress=progress, log=log,
                # a synthetic source follows cues a person or a browser sees on wall time
                wall_clock=needs_wall_clock(opts.cues, opts.lsl_markers),
                observers=[MontageGuard(folder, f"the source {folder.meta['source']}"), recorder,
                           *cues])
    finally:
        recorder.close()
    fif = out / "raw.fif"
    save_fif(raw, fif)
    return raw, out, fif


# ---------------------------------------------------------------- the steps
def check(folder: SessionFolder, opts: SessionOptions, log=print, rerun: bool = False) -> dict:
    """Signal check: per electrode railed / flat / line noise / drift, a go or no-go."""
    def work():
        spec = folder.meta["source"]
        folder.check_montage(*probe_source(spec, opts.seed, opts.subject), f"the source {spec}")
        from brave_sim.session.signal_check import run_signal_check

        out = folder.step_dir("check")
        result = run_signal_check(spec, opts.check_seconds, out, log=log, rerun=rerun)
        bad = [c["name"] for c in result["channels"] if c.get("verdict") != "ok"]
        summary = {"go": bool(result["go"]), "reason": result["reason"], "bad_channels": bad}
        if not result["go"] and not opts.accept_no_go:
            raise BraveError(f"signal check: no-go, {result['reason']} (fix the electrodes and run "
                             f"`brave session check {folder.name}` again, or go on with "
                             "--accept-no-go).")
        if not result["go"]:
            summary["accepted_no_go"] = True
        outputs = {k: out / f for k, f in (("check", "check.json"), ("table", "table.txt"),
                                           ("rerun", "check.rrd")) if (out / f).exists()}
        return outputs, summary
    return _step(folder, "check", work, log)


def calibrate(folder: SessionFolder, opts: SessionOptions, log=print, progress=None) -> dict:
    """A cue-based recording, crash-safe on disk, then saved as FIF and as BIDS."""
    def work():
        from brave_sim.session.recorder import bids_label, save_bids

        cohort = cohort_fits(folder, opts)  # verified once for both
        classes = session_classes(opts, cohort)
        check_trial_length(cohort, classes, opts)
        raw, out, fif = _record(folder, "calibrate", opts, opts.trials, opts.seed, classes, log,
                                progress)
        bids = save_bids(raw, out / "bids", subject=bids_label(folder.name), session="01",
                         task="calibration")
        return ({"stream": out / "stream", "fif": fif, "bids": bids},
                {"classes": list(classes), "trials_per_class": opts.trials, "cues": opts.cues,
                 "seconds": round(raw.times[-1] + 1 / raw.info["sfreq"], 2)})
    return _step(folder, "calibrate", work, log)


def train(folder: SessionFolder, opts: SessionOptions, log=print, progress=None) -> dict:
    """The wearer's decoder: the cohort bundle adapted where it fits, else trained from scratch."""
    def work():
        import mne

        need(folder, "calibrate", "train")
        fif = folder.output("calibrate", "fif")
        if fif is None or not fif.exists():
            raise BraveError(f"the calibration recording {fif} is missing: run "
                             f"`brave session calibrate {folder.name}` again.")
        raw = mne.io.read_raw_fif(fif, preload=True, verbose="error")
        classes = sorted(set(raw.annotations.description))
        event_map = {c: c for c in classes}
        out = folder.step_dir("train") / "bundle"
        data = {"kind": "calibration session", "source": folder.meta["source"],
                "session": folder.name, "file": str(fif)}
        cohort = cohort_fits(folder, opts)
        if cohort is not None and sorted(cohort["classes"]) == classes:
            from brave_sim.decode.transfer import check_method
            from brave_sim.decode.transfer_bundle import adapt_bundle

            check_method(opts.adapt)
            adapt_bundle(opts.cohort_bundle, [raw], event_map, out, opts.adapt,
                         subjects=["wearer"], metadata={"data": data}, log=log)
            how = f"adapted from {opts.cohort_bundle.name} ({opts.adapt})"
        else:
            from brave_sim.decode.train import train_bundle
            from brave_sim.decode.train_settings import TrainOptions

            why = ("the session's classes are not the cohort's" if cohort is not None
                   else "--cohort none" if opts.cohort_bundle is None
                   else "the cohort bundle has another montage or rate")
            train_bundle([raw], event_map, out, TrainOptions.parse(opts.train_options).settings(),
                         metadata={"data": data}, subjects=["wearer"], log=log,
                         progress=progress)
            how = f"trained from scratch ({why})"
        return {"bundle": out}, {"decoder": how, "classes": classes}
    return _step(folder, "train", work, log)


def operating_point(folder: SessionFolder, opts: SessionOptions, log=print,
                    progress=None) -> dict:
    """A second cue session (not trained on), recorded the same way; the threshold it picks
    goes into the session's bundle."""
    def work():
        from brave_sim.decode.bundle import verify_bundle
        from brave_sim.decode.calibration_choices import choose_operating_point
        from brave_sim.decode.operating_point import check_budget

        need(folder, "train", "operating-point")
        check_budget(opts.rest_false, opts.operating_trials)
        bundle = folder.output("train", "bundle")
        classes = verify_bundle(bundle)["classes"]
        raw, out, fif = _record(folder, "operating-point", opts, opts.operating_trials,
                                opts.seed + 1, classes, log, progress)
        pick = choose_operating_point(bundle, raw, opts.rest_false, log=log,
                                      source=folder.meta["source"],
                                      trials_per_class=opts.operating_trials,
                                      session_seed=opts.seed + 1)
        return ({"stream": out / "stream", "fif": fif, "bundle": bundle},
                {"threshold": pick["threshold"], "rest_false_movement": pick["rest_false_movement"],
                 "imagery_recall": pick["imagery_recall"], "within_budget": pick["within_budget"],
                 "rest_false_budget": opts.rest_false})
    return _step(folder, "operating-point", work, log)


def enrol(folder: SessionFolder, opts: SessionOptions, log=print, recorder=None) -> dict:
    """Voice enrolment (`brave voice-enroll`) from a folder of clips or the microphone; skipped,
    with a line, when neither was asked for."""
    def work():
        if not (opts.voice_clips or opts.mic):
            log("voice enrolment skipped: no --voice-clips DIR or --mic given")
            return {}, {"skipped": "no voice clips or microphone given"}
        import argparse

        from brave_sim.voice.enrol_cli import voice_enroll

        if not opts.voice_words:
            raise BraveError("voice enrolment needs --voice-words, e.g. marvin=grip,sheila=open.")
        if opts.voice_clips and opts.mic:
            raise BraveError("give --voice-clips DIR or --mic, not both.")
        profile = folder.step_dir("enrol") / "profile"
        args = argparse.Namespace(words=opts.voice_words, mic=opts.mic,
                                  from_dir=Path(opts.voice_clips) if opts.voice_clips else None,
                                  profile=profile, takes=opts.takes, seconds=1.5, device=None)
        voice_enroll(args, recorder=recorder)
        return {"profile": profile}, {"words": opts.voice_words,
                                      "from": "microphone" if opts.mic else opts.voice_clips}
    return _step(folder, "enrol", work, log)


def run(folder: SessionFolder, opts: SessionOptions, log=print) -> dict:
    """One episode (`brave run`) of the scenario with the session's source and decoder, on the
    twin (--backend sim) or the arm (--backend serial), into runs/<k>/."""
    def work():
        from brave_sim.loop import RunFailed, run_episode
        from brave_sim.scenario import check_files, load_scenario

        need(folder, "train", "run")
        if opts.backend not in ("sim", "serial"):
            raise BraveError(f"--backend {opts.backend!r} is not sim (the twin) or serial (the arm).")
        if opts.backend == "serial" and not opts.port:
            raise BraveError("--backend serial needs the arm's --port.")
        spec = folder.meta["source"]
        bundle = folder.output("train", "bundle")
        overrides = {"eeg__source": spec, "eeg__subject": opts.subject, "eeg__cohort_seed": None,
                     "decoder__kind": "bundle", "decoder__bundle": str(bundle.resolve()),
                     "decoder__threshold": 0.0, "decoder__hysteresis": None}  # the bundle's own
        if opts.timeout_s is not None:
            overrides["task__timeout_s"] = opts.timeout_s
        scenario = load_scenario(opts.scenario_file, overrides)
        profile = folder.output("enrol", "profile")
        if profile is not None and scenario.voice.kind == "speech":
            scenario = scenario.with_overrides(voice__profile=str(profile.resolve()))
            check_files(scenario, opts.scenario_file.name)
        folder.check_montage(*probe_source(spec, opts.seed, opts.subject), f"the source {spec}")
        runs = folder.step_dir("run")
        k = 1 + max((int(p.name) for p in runs.iterdir() if p.name.isdigit()), default=0)
        out = runs / str(k)
        try:
            summary = run_episode(scenario, out, seed=opts.run_seed,
                                  backend=opts.backend, port=opts.port)
        except RunFailed as exc:
            raise BraveError(f"the run in {out} failed: {exc}") from exc
        keep = {key: summary.get(key) for key in ("success", "time_to_grasp_s",
                                                  "decoder_travel_share", "reason", "backend")}
        return {"run": out, "summary": out / "summary.json"}, dict(keep, run=k,
                                                                    scenario=scenario.name)
    return _step(folder, "run", work, log)


def report(folder: SessionFolder, opts: SessionOptions | None = None, log=print) -> dict:
    """The HTML session report from whatever the folder holds."""
    def work():
        from brave_sim.session.report import build_report

        path = build_report(folder)
        log(f"report: {path}")
        return {"report": path}, {"steps_done": [s for s in STEPS if folder.done(s)]}
    return _step(folder, "report", work, log)


#: step name -> its function (the CLI's sub-commands and `resume`)
STEP_FUNCTIONS = {"check": check, "calibrate": calibrate, "train": train,
                  "operating-point": operating_point, "enrol": enrol, "run": run, "report": report}


#: the steps that take a progress reporter (brave_sim.progress)
WITH_PROGRESS = ("calibrate", "train", "operating-point")


def run_step(step: str, folder: SessionFolder, opts: SessionOptions, log=print, progress=None,
             **kw) -> dict:
    """One step by name (the progress reporter goes to the steps that take one)."""
    if step in WITH_PROGRESS:
        kw["progress"] = progress
    return STEP_FUNCTIONS[step](folder, opts, log=log, **kw)


def resume(folder: SessionFolder, opts: SessionOptions, log=print, progress=None) -> list[str]:
    """Run the steps not done yet, in order, then the report; stops at the first that fails."""
    ran = []
    for step in STEPS:
        if folder.done(step):
            continue
        run_step(step, folder, opts, log=log, progress=progress)
        ran.append(step)
    report(folder, opts, log=log)
    return ran + ["report"]
