"""One factory for every EEG source, from a spec (`brave_sim.eeg.spec`: configuration, not code).

- `synthetic`: the simulated subject `subject` of the cohort drawn from `seed` (or kw `params`,
  a SubjectParams; kw `artifacts`: an ArtifactConfig or names such as "blink,emg")
- `replay:FILE`: a recording played straight (kw: realtime, loop)
- `intent-replay:FILE[,FILE...]`: real trials that follow the intent (kw: label_map, crossfade_s)
- `lsl:NAME` (or `lsl:` for the first stream of type EEG): any LSL EEG stream
- `brainflow:BOARD[,KEY=VALUE...]`: a BrainFlow board (kw or spec keys: serial_port, file, gain),
  e.g. `brainflow:cyton_daisy,serial_port=/dev/ttyUSB0` or `brainflow:playback,file=rec.csv`, so
  one spec string names a whole source (a session folder keeps just that string)

Every source comes wrapped in a `MonitoredSource`, so `chunk.faults` flags bad input.
"""
from __future__ import annotations

from brave_sim.eeg.artifacts import ArtifactConfig
from brave_sim.eeg.quality import MonitoredSource
from brave_sim.eeg.spec import SourceSpec
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ


def _artifacts(value) -> ArtifactConfig | None:
    if value is None or isinstance(value, ArtifactConfig):
        return value
    if isinstance(value, str):
        value = [v for v in value.split(",") if v]
    return ArtifactConfig.from_names(list(value)) if value else None


def make_source(spec: "str | SourceSpec", clock, seed: int = 0, subject: int = 0, monitor: bool = True,
                **kw):
    """Build the source a spec (or its string) names (see the module text); `monitor=False`
    gives it bare."""
    spec = SourceSpec.parse(spec)
    kind = spec.kind
    sfreq = float(kw.pop("sfreq", CYTON_DAISY_SFREQ))
    own_channels = "ch_names" in kw and kw["ch_names"] is None  # keep the file's channels
    target = tuple(kw.get("ch_names") or CYTON_DAISY_CHANNELS)
    if kind == "synthetic":
        from brave_sim.eeg.synthetic import SyntheticEEG, cohort_member

        params = kw.pop("params", None)
        if params is None:
            params = cohort_member(subject, seed)
        src = SyntheticEEG(params, clock, seed=seed, artifacts=_artifacts(kw.pop("artifacts", None)),
                           sfreq=sfreq, chunk=int(kw.pop("chunk", 1)))
    elif kind == "replay":
        from brave_sim.eeg.replay import ReplaySource

        src = ReplaySource(spec.files[0], clock, realtime=kw.pop("realtime", True), loop=kw.pop("loop", False),
                           ch_names=kw.pop("ch_names", CYTON_DAISY_CHANNELS), sfreq=sfreq)
    elif kind == "intent-replay":
        from brave_sim.eeg.replay import IntentReplaySource

        src = IntentReplaySource(list(spec.files), clock, label_map=kw.pop("label_map", None),
                                 crossfade_s=kw.pop("crossfade_s", 0.25),
                                 ch_names=kw.pop("ch_names", CYTON_DAISY_CHANNELS), sfreq=sfreq,
                                 shuffle=kw.pop("shuffle", False), seed=seed,
                                 movement_from_s=kw.pop("movement_from_s", 0.0))
    elif kind == "lsl":
        from brave_sim.eeg.lsl import LSLSource

        src = LSLSource(spec.stream, clock, stream_type=kw.pop("stream_type", "EEG"),
                        timeout=kw.pop("timeout", 5.0))
    elif kind == "brainflow":
        from brave_sim.eeg.board import BrainFlowSource

        for key, value in spec.board_options.items():
            if kw.get(key) is None:
                kw[key] = value
        src = BrainFlowSource(spec.board, clock, serial_port=kw.pop("serial_port", None),
                              file=kw.pop("file", None), gain=int(kw.pop("gain", 8)), sfreq=sfreq)
    else:
        raise BraveError("EEG source 'none' builds no source")
    unused = [k for k, v in kw.items() if v is not None]
    if unused:
        src.close()
        raise BraveError(f"option{'s' if len(unused) > 1 else ''} {', '.join(unused)} "
                         f"do{'' if len(unused) > 1 else 'es'} not apply to a {kind} source")
    if not monitor:
        return src
    return MonitoredSource(src, clock, ch_names=src.info.ch_names if own_channels else target, sfreq=sfreq)
