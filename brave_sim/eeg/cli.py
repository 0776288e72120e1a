"""`brave synth` (a labelled synthetic data set, one FIF per subject) and `brave stream`
(any EEG source published as LSL EEG and marker outlets)."""
from __future__ import annotations

import json
import logging
from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.interfaces import CLASSES

log = logging.getLogger(__name__)


def _confound(value: str | None) -> dict:
    if not value:
        return {}
    kind, _, cls = value.partition(":")
    return {"confound": kind, "confound_class": cls or "left"}


def _artifact_config(names: str | None, line_hz: float, confound: str | None):
    from brave_sim.eeg.artifacts import ArtifactConfig

    listed = [n.strip() for n in (names or "").split(",") if n.strip()]
    extra = _confound(confound)
    if not listed and not extra:
        return None
    cfg = ArtifactConfig.from_names(listed, line_hz=line_hz, **extra)
    if extra and extra["confound"] not in listed:
        raise BraveError(f"the {extra['confound']} confound needs --artifacts to include {extra['confound']}")
    return cfg


def cmd_synth(args) -> int:
    from brave_sim.eeg.synthetic import make_cohort, synthesize_session

    classes = tuple(c.strip() for c in args.classes.split(",") if c.strip())
    bad = [c for c in classes if c not in CLASSES]
    if bad or not classes:
        raise BraveError(f"classes must come from {', '.join(CLASSES)}, not {args.classes!r}")
    if args.subjects < 1 or args.trials < 1:
        raise BraveError("--subjects and --trials must be at least 1")
    art = _artifact_config(args.artifacts, args.line_hz, args.confound)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cohort = make_cohort(args.subjects, args.seed)
    files = []
    for subject in cohort:
        raw = synthesize_session(subject, args.trials, classes, seed=args.seed + subject.subject_id,
                                 artifacts=art, trial_s=args.trial_s, rest_s=args.rest_s)
        path = out / f"sub-{subject.subject_id:02d}_synthetic_raw.fif"
        raw.save(path, overwrite=True, verbose="error")
        files.append(path.name)
    meta = {"generator": "brave_sim.eeg.synthetic", "seed": args.seed, "classes": classes,
            "trials_per_class": args.trials, "trial_s": args.trial_s, "rest_s": args.rest_s,
            "artifacts": art.as_dict() if art else None, "units": "V (MNE FIF)",
            "subjects": [dict(s.as_dict(), file=f) for s, f in zip(cohort, files)]}
    (out / "cohort.json").write_text(json.dumps(meta, indent=1))
    print(f"wrote {len(files)} subject file(s) and cohort.json to {out}")
    return 0


def brainflow_options(args) -> dict:
    """--serial-port, --file and --gain as a BrainFlow source's options (an error elsewhere)."""
    from brave_sim.eeg.spec import SourceSpec

    if SourceSpec.parse(args.source).kind == "brainflow":
        return {"serial_port": args.serial_port, "file": args.file, "gain": args.gain}
    if args.serial_port or args.file:
        raise BraveError("--serial-port and --file apply to brainflow sources only")
    return {}


def cmd_stream(args) -> int:
    from brave_sim.clock import WallClock
    from brave_sim.eeg.lsl import LSLPublisher
    from brave_sim.eeg.sources import make_source
    from brave_sim.eeg.spec import SourceSpec

    clock = WallClock()
    spec = SourceSpec.parse(args.source)
    kw = brainflow_options(args)
    if spec.kind == "synthetic":
        kw["artifacts"] = _artifact_config(args.artifacts, args.line_hz, None)
    if spec.kind == "replay":
        kw["loop"] = True
    src = make_source(spec, clock, seed=args.seed, subject=args.subject, monitor=False, **kw)
    pub = LSLPublisher(src.info, name=args.name, clock=clock)
    intent_driven = hasattr(src, "set_intent")
    classes = [c for c in CLASSES]
    period, cycle = 1.0 / 25, args.trial_s + args.rest_s
    print(f"streaming {src.info.name} as LSL '{args.name}' ({len(src.info.ch_names)} ch, "
          f"{src.info.sfreq:g} Hz) and '{args.name}-markers'; Ctrl-C stops")
    trial, phase = -1, None
    try:
        while args.duration is None or clock.now() < args.duration:
            t = clock.now()
            if intent_driven:
                k, in_trial = int(t // cycle), (t % cycle) >= args.rest_s
                label = classes[k % len(classes)] if in_trial else "idle"
                if (k, in_trial) != (trial, phase):
                    trial, phase = k, in_trial
                    src.set_intent(label)
                    pub.marker(f"cue:{label}" if in_trial else "rest", t)
            pub.push(src.read())
            clock.sleep_until(t + period)
    except KeyboardInterrupt:
        pass
    finally:
        src.close()
    print(f"sent {pub.n_pushed} samples in {clock.now():.1f} s")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("synth", help="write a labelled synthetic EEG data set (one FIF per subject)")
    p.add_argument("--subjects", type=int, default=1)
    p.add_argument("--trials", type=int, default=20, help="trials per class")
    p.add_argument("--classes", default="left,right,idle")
    p.add_argument("--artifacts", default=None,
                   help="comma list of blink,heog,emg,line,drift,pop,railed")
    p.add_argument("--line-hz", type=float, default=50.0, help="mains frequency, 50 or 60")
    p.add_argument("--confound", default=None,
                   help="KIND:CLASS, e.g. blink:left: that artifact comes mostly with that class")
    p.add_argument("--trial-s", type=float, default=4.0)
    p.add_argument("--rest-s", type=float, default=2.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_synth)

    s = subparsers.add_parser("stream", help="publish an EEG source as an LSL stream (with markers)")
    s.add_argument("--source", default="synthetic",
                   help="synthetic | replay:FILE | intent-replay:FILE[,FILE] | brainflow:BOARD | lsl:NAME")
    s.add_argument("--name", default="brave-eeg")
    s.add_argument("--duration", type=float, default=None, help="seconds (default: until Ctrl-C)")
    s.add_argument("--serial-port", default=None)
    s.add_argument("--file", default=None, help="BrainFlow playback file (brainflow:playback)")
    s.add_argument("--gain", type=int, default=8)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--subject", type=int, default=0)
    s.add_argument("--artifacts", default=None)
    s.add_argument("--line-hz", type=float, default=50.0)
    s.add_argument("--trial-s", type=float, default=4.0)
    s.add_argument("--rest-s", type=float, default=2.0)
    s.set_defaults(func=cmd_stream)
