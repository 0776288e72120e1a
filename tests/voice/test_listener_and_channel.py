import threading

import numpy as np

from brave_sim.clock import SimClock, WallClock
from brave_sim.voice import read_wav
from brave_sim.voice.channel import SpeechVoiceChannel
from brave_sim.voice.listener import Utterance, VoiceListener


class _GatedRecognizer:
    """Wraps the real recogniser; it may only finish once the test opens the gate."""

    def __init__(self, inner):
        self.inner = inner
        self.gate = threading.Event()
        self.started = threading.Event()
        self.last_timing = {}

    def recognize(self, samples, t=0.0):
        self.started.set()
        self.gate.wait(30)
        command = self.inner.recognize(samples, t)
        self.last_timing = self.inner.last_timing
        return command


def test_listener_poll_never_waits_for_recognition(default_recognizer, heldout_clips):
    gated = _GatedRecognizer(default_recognizer)
    listener = VoiceListener(gated, WallClock()).start()
    clip = read_wav(heldout_clips("right", 1)[0])
    assert listener.submit(Utterance(clip, 0.0, "right"))
    assert gated.started.wait(30)
    assert listener.poll() == []          # recognition is still running: poll returns at once
    for _ in range(20):                   # submitting more never blocks either (queue bound)
        listener.submit(Utterance(clip, 0.0, "right"))
    assert listener.dropped >= 20 - 16
    gated.gate.set()
    listener.stop(timeout=60)
    commands = listener.poll()
    assert commands and all(c.latency_s >= 0 for c in commands)
    assert listener.log[0][0] == "right"


def _headless_run(recognizer, seed, **kw):
    clock = SimClock()
    channel = SpeechVoiceChannel(recognizer, clock, seed=seed, **kw)
    assert channel.say("stop", 1.0) > 1.0
    channel.say("yes", 3.0)
    early = channel.poll(1.5)              # still speaking: nothing yet
    got = []
    for k in range(1, 150):                # to 10 s: a command waits for its measured compute
        got += channel.poll(k / 15)        # time, which a busy host stretches
    return early, got, channel.log


def test_headless_channel_stamps_commands_after_the_speech(default_recognizer):
    early, got, log = _headless_run(default_recognizer, 0)
    assert early == []
    recognised = [e for e in log if e["recognised"]]
    assert [c.word for c in got] == [e["recognised"] for e in recognised]
    for c, e in zip(got, recognised):      # measured compute time, rounded up to 0.1 s
        assert c.t >= e["t_end"] + 0.1 - 1e-9 and c.latency_s >= e["compute_s"]
    assert all(e["source"].startswith("speech-commands:") for e in log)


def test_headless_channel_is_deterministic_for_a_seed(default_recognizer):
    a = _headless_run(default_recognizer, 0, fixed_latency_s=0.1)[1]
    b = _headless_run(default_recognizer, 0, fixed_latency_s=0.1)[1]
    assert a and a == b                    # same seed: same commands at the same times
    sources = [_headless_run(default_recognizer, s)[2][0]["source"] for s in (0, 1, 2)]
    assert len(set(sources)) > 1           # another seed picks other clips


def test_channel_synthesises_words_without_recordings(default_recognizer):
    channel = SpeechVoiceChannel(default_recognizer, SimClock(), seed=3)
    channel.say("elbow", 0.0)
    channel.poll(5.0)
    assert channel.log[0]["source"].startswith("espeak:")


def test_live_channel_recognises_in_its_thread(default_recognizer, heldout_clips):
    clock = WallClock()
    channel = SpeechVoiceChannel(default_recognizer, clock, seed=0)
    channel.submit(read_wav(heldout_clips("left", 1)[0]), clock.now(), label="left")
    channel._listener.stop(timeout=60)     # wait for the thread to finish its work
    assert channel._listener.log and channel._listener.log[0][0] == "left"
    channel.close()
