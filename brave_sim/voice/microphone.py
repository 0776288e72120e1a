"""Live input devices through PortAudio (python `sounddevice`): list them, pick one, open it.

Every voice part that hears a real microphone opens it here (`brave listen --mic`, a scenario's
`voice.input = "mic"`, recording enrolment clips), so a missing PortAudio, no input device or
an unknown `--device` is the same one BraveError sentence everywhere. Audio comes out in the
voice path's one shape (16 kHz mono int16, brave_sim.voice._audio): a device that cannot run
at 16 kHz is opened at its own rate and each block is resampled.
"""
from __future__ import annotations

import math

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice._audio import SAMPLE_RATE, as_int16_mono

#: samples per block at 16 kHz: two VAD frames, 64 ms
BLOCK = 1024
#: the level of digital silence, in dB relative to full scale
FLOOR_DB = -96.0


def portaudio():
    """The sounddevice module, or one sentence saying what is missing."""
    try:
        import sounddevice
    except (ImportError, OSError) as exc:
        raise BraveError(f"a live microphone needs sounddevice and the PortAudio library "
                         f"(pip install sounddevice; apt-get install libportaudio2): {exc}.") from None
    return sounddevice


def rescan() -> None:
    """Make PortAudio list the devices again (one plugged in, or a sound server back, since).

    Only while no stream of this process is open: PortAudio lists devices once at start-up."""
    sd = portaudio()
    sd._terminate()
    sd._initialize()


def input_devices() -> list[dict]:
    """Every device with an input channel: index, name, channels, default rate, host API, default."""
    sd = portaudio()
    try:
        devices = sd.query_devices()
        apis = sd.query_hostapis()
        default_in = sd.default.device[0]
    except sd.PortAudioError as exc:
        raise BraveError(f"PortAudio cannot list the audio devices ({exc}).") from None
    return [{"index": d["index"], "name": d["name"], "channels": d["max_input_channels"],
             "rate": d["default_samplerate"], "hostapi": apis[d["hostapi"]]["name"],
             "default": d["index"] == default_in}
            for d in devices if d["max_input_channels"] > 0]


def require_input_devices() -> list[dict]:
    """input_devices(), or one sentence when there is none."""
    devices = input_devices()
    if not devices:
        raise BraveError("no audio input device found (PortAudio lists none): connect a microphone "
                         "or start the sound server, and see `brave listen --list-devices`.")
    return devices


def find_input_device(spec: str | int | None = None) -> int:
    """The index of the input device `spec` names: an index, an exact name, or a part of one
    name (case ignored); None: the system's default input."""
    devices = require_input_devices()
    if spec is None or str(spec).strip() == "":
        default = [d for d in devices if d["default"]]
        return (default or devices)[0]["index"]
    text = str(spec).strip()
    if text.lstrip("-").isdigit():
        index = int(text)
        if any(d["index"] == index for d in devices):
            return index
        raise BraveError(f"there is no input device {index}; input devices: {_names(devices)}.")
    exact = [d for d in devices if d["name"].lower() == text.lower()]
    partial = [d for d in devices if text.lower() in d["name"].lower()]
    found = exact or partial
    if len(found) == 1:
        return found[0]["index"]
    if not found:
        raise BraveError(f"no input device is called {text!r}; input devices: {_names(devices)}.")
    raise BraveError(f"{text!r} names several input devices ({_names(found)}); give its index.")


def _names(devices: list[dict]) -> str:
    return ", ".join(f"{d['index']} {d['name']!r}" for d in devices)


def open_input(device: str | int | None = None, samplerate: int = SAMPLE_RATE, blocksize: int = BLOCK,
               callback=None):
    """An unstarted int16 mono InputStream on `device` (see find_input_device) at `samplerate`,
    else at the device's own rate (`stream.samplerate` says which; `to_voice_rate` converts).

    With `callback(indata, frames, time, status)` it runs in PortAudio's thread, else read it
    with `stream.read(n)`. Low latency is asked for: every buffer delays the command."""
    sd = portaudio()
    index = find_input_device(device)
    info = sd.query_devices(index)
    errors = []
    for rate in dict.fromkeys([int(samplerate), int(info["default_samplerate"])]):
        block = int(round(blocksize * rate / samplerate))
        try:
            return sd.InputStream(device=index, samplerate=rate, channels=1, dtype="int16",
                                  blocksize=block, latency="low", callback=callback)
        except (sd.PortAudioError, ValueError) as exc:
            errors.append(f"{rate} Hz: {exc}")
    raise BraveError(f"input device {index} {info['name']!r} cannot be opened ({'; '.join(errors)}).")


def to_voice_rate(block: np.ndarray, rate: float) -> np.ndarray:
    """A block read from a stream opened by open_input, as 16 kHz mono int16."""
    x = np.asarray(block)
    if x.ndim == 2:
        x = x[:, 0]
    return x.astype(np.int16, copy=True) if int(rate) == SAMPLE_RATE else as_int16_mono(x, int(rate))


def record(seconds: float, device: str | int | None = None) -> np.ndarray:
    """`seconds` of the device as 16 kHz mono int16 (e.g. an enrolment clip), blocking."""
    if not seconds > 0:
        raise BraveError("a recording must last more than 0 seconds.")
    stream = open_input(device)
    n = int(math.ceil(seconds * stream.samplerate))
    try:
        with stream:
            block, _ = stream.read(n)
    except portaudio().PortAudioError as exc:
        raise BraveError(f"the input device stopped while recording ({exc}).") from None
    return to_voice_rate(block, stream.samplerate)


def level_db(samples: np.ndarray) -> float:
    """The RMS level of int16 samples in dB relative to full scale (FLOOR_DB for silence)."""
    x = np.asarray(samples, dtype=np.float64)
    if x.size == 0:
        return FLOOR_DB
    rms = math.sqrt(float(np.mean(x * x))) / 32768.0
    return max(FLOOR_DB, 20.0 * math.log10(rms)) if rms > 0 else FLOOR_DB


def level_bar(db: float, width: int = 30, low: float = -70.0) -> str:
    """A text meter for a terminal: `low` dBFS empty, 0 dBFS full."""
    filled = int(round(width * min(1.0, max(0.0, (db - low) / -low))))
    return "#" * filled + "-" * (width - filled)
