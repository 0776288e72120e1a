"""End of speech -> command through a real sound server (not a test): the live microphone path.

    .venv/bin/python benchmarks/bench_voice_live.py [--clips 40] [--gap 1.2] [--backend NAME]
                                                    [--early-fire-frames K] [--repeat] [--early-threshold T]

A private PulseAudio with a null sink (tests.helpers.soundserver) stands in for the room: each
clip is written into the sink through one pacat pipe kept open, so the moment it is handed to
the server is known; LiveInput hears the sink's monitor through PortAudio and ALSA's pulse plugin,
the Endpointer cuts the utterance, a VoiceListener recognises it. End of speech = the time the
clip was handed over + the clip's speech offset (the last Silero VAD frame over 0.5 in the clip
alone); command = the listener's time stamp when it emitted the command. So the figure holds
the sound server's and PortAudio's buffers, the wait for the cut (the endpointer's hangover,
0.3 s of silence before an utterance is closed, or with early firing K > 0 frames, the default
listener.EARLY_FIRE_FRAMES, K x 32 ms) and recognition. Printed: p50/p95 of that, and of the
listener's own part (end of the utterance it was heard in, endpointed or early cut -> command), and the
slowest clips' two parts. Clips: real Speech Commands words of the
development (val) speakers of models/kws_split.json, never the test speakers; words right,
wrong or missed are counted too (not an accuracy figure: too few clips, one speaker set).
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

WORDS = ("yes", "no", "stop", "go", "up", "down", "left", "right")


def percentiles(seconds) -> str:
    ms = 1e3 * np.asarray(seconds, float)
    return f"p50 {np.percentile(ms, 50):6.0f} ms  p95 {np.percentile(ms, 95):6.0f} ms  (n={len(ms)})"


def speech_end_s(vad, samples) -> float:
    """Seconds from the clip's start to the end of its last speech frame."""
    from brave_sim.voice._audio import SAMPLE_RATE
    from brave_sim.voice.vad import FRAME

    probs = vad.frame_probabilities(samples)
    speech = np.flatnonzero(probs >= 0.5)
    return (speech[-1] + 1) * FRAME / SAMPLE_RATE if len(speech) else len(samples) / SAMPLE_RATE


def pick_clips(n: int):
    from brave_sim.paths import shared_data_dir
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.dataset import load_split, speaker_of

    val = set(load_split(KWS_SPLIT)["speakers"]["val"])
    per_word = {w: [p for p in sorted((shared_data_dir() / "speech" / w).glob("*.wav")) if speaker_of(p) in val]
                for w in WORDS}
    clips, i = [], 0
    while len(clips) < n and any(len(v) > i for v in per_word.values()):
        clips += [(w, v[i]) for w, v in per_word.items() if len(v) > i]
        i += 1
    return clips[:n]


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--clips", type=int, default=40)
    p.add_argument("--gap", type=float, default=1.2, help="silence after each clip, seconds")
    p.add_argument("--backend", default=None, help="recogniser back-end (default: the shipped default)")
    p.add_argument("--early-fire-frames", type=int, default=None,
                   help="Endpointer.early_fire_frames (0: endpointed only; default: listener.EARLY_FIRE_FRAMES)")
    p.add_argument("--repeat", action="store_true", help="Endpointer(early_fire_repeat=True)")
    p.add_argument("--early-threshold", type=float, default=None,
                   help="Endpointer.early_fire_threshold (default: listener.EARLY_FIRE_THRESHOLD)")
    a = p.parse_args()

    from tests.helpers.soundserver import SoundServer

    server = SoundServer(tempfile.mkdtemp(prefix="brave-pulse-")).start()
    os.environ.update(server.env)  # before PortAudio starts in this process
    from brave_sim.clock import WallClock
    from brave_sim.voice._audio import SAMPLE_RATE, read_wav
    from brave_sim.voice.listener import Endpointer, VoiceListener
    from brave_sim.voice.live import LiveInput
    from brave_sim.voice.recognizer import DEFAULT_BACKEND, CommandRecognizer

    recognizer = CommandRecognizer(a.backend or DEFAULT_BACKEND)
    clips = pick_clips(a.clips)
    audio = [(w, read_wav(path)) for w, path in clips]
    offsets = [speech_end_s(recognizer.vad, x) for _, x in audio]
    clock = WallClock()
    listener = VoiceListener(recognizer, clock).start()
    endpointer = Endpointer(recognizer.vad, early_fire_frames=a.early_fire_frames,
                            early_fire_repeat=True if a.repeat else None, early_fire_threshold=a.early_threshold)
    live = LiveInput(listener.submit, clock, "pulse", endpointer).start()
    player = server.player()
    try:
        while live.level is None:  # audio flowing from the monitor source
            time.sleep(0.05)
        time.sleep(0.5)
        played = []
        for (word, x), offset in zip(audio, offsets):
            t_write = clock.now()
            player.play(x)
            played.append((word, t_write, t_write + offset))
            time.sleep(len(x) / SAMPLE_RATE + a.gap)
        time.sleep(1.0)
        commands = listener.poll()
    finally:
        player.close()
        live.stop()
        listener.stop()
        server.stop()

    end_to_end, own, right, wrong, missed, extra, slow = [], [], 0, 0, 0, 0, []
    for k, (word, t_write, t_speech_end) in enumerate(played):
        t_next = played[k + 1][1] if k + 1 < len(played) else float("inf")
        heard = [c for c in commands if t_write <= c.t < t_next]
        if not heard:
            missed += 1
            continue
        extra += len(heard) - 1
        c = heard[0]
        if c.word != word:
            wrong += 1
            continue
        right += 1
        end_to_end.append(c.t - t_speech_end)
        own.append(c.latency_s)
        slow.append((c.t - t_speech_end, c.latency_s, word))
    print(f"{len(played)} clips of {len(WORDS)} words (val speakers), back-end {recognizer.backend_name}, "
          f"early_fire_frames {endpointer.early}{' repeat' if endpointer.repeat else ''}, early level {endpointer.early_threshold}, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"heard right {right}, wrong word {wrong}, missed {missed}, commands after a clip's first {extra}; "
          f"input faults {live.faults}, "
          f"overflows {live.overflows}")
    if end_to_end:
        print(f"end of speech -> command, through the sound server: {percentiles(end_to_end)}")
        print(f"  of it, end of the cut utterance -> command:       {percentiles(own)}")
        print("  slowest: " + ", ".join(f"{w} {1e3 * e:.0f} ms (speech end -> cut {1e3 * (e - o):.0f}, "
                                        f"cut -> command {1e3 * o:.0f})" for e, o, w in sorted(slow)[::-1][:4]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
