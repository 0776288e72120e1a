"""Early firing (Endpointer.early_fire_frames, VoiceListener.hear): a word is heard a few frames
after speech ends, not after the hangover; never twice; k = 0 is endpointed recognition only.

Real clips here are the development `val` speakers' (models/kws_split.json), not test speakers."""
import numpy as np
import pytest

from brave_sim.clock import SimClock
from brave_sim.interfaces import Command
from brave_sim.voice import read_wav
from brave_sim.voice._audio import SAMPLE_RATE
from brave_sim.voice.dataset import load_split, speaker_of
from brave_sim.voice.listener import Endpointer, Utterance, VoiceListener
from brave_sim.voice.recognizers import KWS_SPLIT
from brave_sim.voice.vad import FRAME

K = 3
LEAD, TAIL = 8000, 16000


class _FrameVAD:
    """A stand-in for SileroVAD in the Endpointer: a frame is speech when it is not all zeros."""

    _sr = None

    class _session:
        @staticmethod
        def run(_, feeds):
            x = feeds["input"][0, -FRAME:]
            return np.array([[1.0 if np.any(x) else 0.0]], np.float32), feeds["state"]


def _frames(*pattern):
    """int16 audio: 's' a speech frame, '.' a silent one."""
    return np.concatenate([np.full(FRAME, 1000 if c == "s" else 0, np.int16) for c in pattern])


def _cut(pattern, k, hangover_s=0.3, repeat=False):
    ep = Endpointer(_FrameVAD(), hangover_s=hangover_s, pre_roll_s=0.0, early_fire_frames=k,
                    early_fire_repeat=repeat)
    audio = _frames(*pattern)
    return ep.feed(audio, len(audio) / SAMPLE_RATE)


def test_the_endpointer_cuts_a_partial_after_k_silent_frames():
    utts = _cut("...ssss" + "." * 12, K)
    assert [u.partial for u in utts] == [True, False]
    early, final = utts
    assert early.key == final.key and len(early.samples) == (4 + K) * FRAME
    assert final.t_end - early.t_end == pytest.approx((9 - K) * FRAME / SAMPLE_RATE)
    assert early.speech_frames == final.speech_frames == 4


def test_each_pause_within_an_utterance_gives_a_partial_and_speech_after_it_is_seen():
    utts = _cut("ssss...ss" + "." * 12, K)
    assert [u.partial for u in utts] == [True, True, False]
    assert len({u.key for u in utts}) == 1
    assert utts[0].speech_frames == 4 and utts[1].speech_frames == utts[2].speech_frames == 9


def test_repeat_cuts_again_every_k_silent_frames_until_the_endpoint():
    assert [len(u.samples) // FRAME for u in _cut("ssss" + "." * 12, 2, repeat=True)] == [6, 8, 10, 12, 13]
    assert [u.partial for u in _cut("ssss" + "." * 12, 3, repeat=True)] == [True, True, False]
    assert [u.partial for u in _cut("ssss" + "." * 12, 3)] == [True, False]


def test_the_listener_thread_skips_a_partial_behind_a_newer_piece_of_its_utterance():
    listener = VoiceListener(_Scripted({}), SimClock())
    listener._inbox.put(_utt(7, 4, True, key=1))
    assert not listener._newer_waiting(2) and listener._newer_waiting(1)


def test_off_cuts_exactly_the_endpointed_utterances():
    pattern = "..ssss...ss" + "." * 12 + "sss" + "." * 10
    off = _cut(pattern, 0)
    assert not any(u.partial for u in off) and len(off) == 2
    assert [u.partial for u in _cut(pattern, 0, repeat=True)] == [False, False]
    for on in (_cut(pattern, K), _cut(pattern, 1, repeat=True)):
        finals = [u for u in on if not u.partial]
        assert [(u.samples.tobytes(), u.t_end) for u in off] == [(u.samples.tobytes(), u.t_end) for u in finals]
    assert all(u.partial is False for u in _cut(pattern, 9))  # at or over the hangover: no partial
    with pytest.raises(ValueError):
        Endpointer(_FrameVAD(), early_fire_frames=-1)


class _LevelVAD(_FrameVAD):
    """A stand-in whose speech probability is a frame's sample value / 1000."""

    class _session:
        @staticmethod
        def run(_, feeds):
            x = feeds["input"][0, -FRAME:]
            return np.array([[float(x[0]) * 32768.0 / 1000.0]], np.float32), feeds["state"]


def _levels(pattern):
    """'s' probability 1.0, 'm' 0.6 (over the VAD's 0.5), '.' 0."""
    return np.concatenate([np.full(FRAME, {"s": 1000, "m": 600, ".": 0}[c], np.int16) for c in pattern])


def _cut_levels(pattern, early_threshold, k=1, repeat=False):
    ep = Endpointer(_LevelVAD(), pre_roll_s=0.0, early_fire_frames=k, early_fire_repeat=repeat,
                    early_fire_threshold=early_threshold)
    audio = _levels(pattern)
    return ep.feed(audio, len(audio) / SAMPLE_RATE)


def test_a_stricter_early_level_cuts_in_a_tail_the_vad_still_calls_speech():
    pattern = "sss" + "mmmm" + "." * 12
    at_vad = _cut_levels(pattern, 0.5)
    strict = _cut_levels(pattern, 0.8)
    # at the VAD's own level the tail is speech: the first cut comes one frame after it
    assert [len(u.samples) // FRAME for u in at_vad] == [8, 16]
    # at 0.8 the first tail frame is already a pause; speech_frames stop at the last loud frame
    assert [len(u.samples) // FRAME for u in strict] == [4, 16]
    assert [u.speech_frames for u in strict] == [3, 3] and [u.speech_frames for u in at_vad] == [7, 7]
    # the endpoint still waits for the hangover under the VAD's level
    assert strict[-1].t_end == at_vad[-1].t_end and not strict[-1].partial


def test_no_early_cut_before_the_utterance_reaches_the_early_level():
    utts = _cut_levels("mmm" + "sss" + "." * 12, 0.8, repeat=True)
    assert [len(u.samples) // FRAME for u in utts if u.partial][0] == 7   # after the loud frames
    assert all(len(u.samples) // FRAME > 6 for u in utts)


def test_the_early_level_at_the_vad_threshold_cuts_where_the_vad_pauses_do():
    """Level = threshold is look 2's endpointer: every cut where the VAD's own silence count says."""
    pattern = "..ssmm.mss" + "." * 12 + "smm" + "." * 10 + "ss..s" + "." * 9
    for k, repeat in ((1, False), (1, True), (2, True), (3, False)):
        utts = _cut_levels(pattern, 0.5, k=k, repeat=repeat)
        speech = [c != "." for c in pattern]
        expect, start, silent, last = [], None, 0, 0
        for i, sp in enumerate(speech):            # the old rule, restated on the pattern
            if start is None:
                if sp:
                    start, silent, last = i, 0, i + 1
                continue
            silent = 0 if sp else silent + 1
            last = i + 1 if sp else last
            ended = silent >= 9
            early = 0 < silent and (silent % k == 0 if repeat else silent == k)
            if ended or early:
                expect.append((i + 1 - start, not ended, last - start))
            if ended:
                start = None
        assert [(len(u.samples) // FRAME, u.partial, u.speech_frames) for u in utts] == expect


def test_the_early_level_at_the_vad_threshold_counts_pauses_as_the_endpoint_does():
    from brave_sim.voice import listener

    pattern = "..ssmm.mss" + "." * 12
    # at 0.5 every 'm' is speech: cuts one frame into each pause under the VAD's level
    assert [(len(u.samples) // FRAME, u.partial, u.speech_frames) for u in _cut_levels(pattern, 0.5)] == \
        [(5, True, 4), (9, True, 8), (17, False, 8)]
    # the shipped default is the stricter level look 3 chose: the 'm' frames are already pause
    assert listener.EARLY_FIRE_THRESHOLD == 0.7
    assert [(len(u.samples) // FRAME, u.partial) for u in _cut_levels(pattern, None)] == \
        [(3, True), (9, True), (17, False)]
    with pytest.raises(ValueError):
        Endpointer(_LevelVAD(), early_fire_threshold=0.4)


class _Scripted:
    """A recogniser that hears a word from the utterance's length in frames (`by_frames`)."""

    def __init__(self, by_frames):
        self.by_frames = by_frames
        self.calls = 0
        self.last_timing = {"total_s": 0.01}

    def recognize(self, samples, t=0.0):
        self.calls += 1
        word = self.by_frames.get(len(samples) // FRAME)
        if word is None:
            return None
        kind = {"stop": "stop", "go": "go", "yes": "confirm", "no": "reject"}[word]
        return Command(kind, None, word, 0.9, t=t)


def _utt(frames, speech_frames, partial, key=1):
    return Utterance(np.zeros(frames * FRAME, np.int16), frames * 0.032, key=key, partial=partial,
                     speech_frames=speech_frames)


def _heard(by_frames, utts):
    listener = VoiceListener(_Scripted(by_frames), SimClock())
    return [c.word for u in utts if (c := listener.hear(u)) is not None], listener


def test_a_fired_utterance_is_not_heard_again_at_its_endpoint():
    words, listener = _heard({7: "yes", 13: "yes"}, [_utt(7, 4, True), _utt(13, 4, False)])
    assert words == ["yes"] and listener.recognizer.calls == 1 and len(listener.log) == 1


def test_a_rejected_partial_leaves_the_decision_to_the_endpoint():
    words, listener = _heard({13: "no"}, [_utt(7, 4, True), _utt(13, 4, False)])
    assert words == ["no"] and listener.log == [("", "no", 13 * 0.032, 0.01)]


def test_speech_after_the_fired_cut_emits_only_another_command_and_never_overrides_stop():
    resumed = [_utt(7, 4, True), _utt(12, 9, True), _utt(18, 9, False)]
    assert _heard({7: "yes", 18: "yes"}, resumed)[0] == ["yes"]          # same command: once
    assert _heard({7: "yes", 18: "no"}, resumed)[0] == ["yes", "no"]     # another command: emitted
    assert _heard({7: "stop", 18: "go"}, resumed)[0] == ["stop"]         # a stop stands
    assert _heard({12: "go", 18: "yes"}, resumed)[0] == ["go"]           # fired at the second pause


def test_whole_utterances_without_a_key_are_decided_as_before():
    words, listener = _heard({13: "go"}, [Utterance(np.zeros(13 * FRAME, np.int16), 1.0)] * 2)
    assert words == ["go", "go"] and listener.recognizer.calls == 2


# ------------------------------------------------------------------ a real clip, the real VAD

@pytest.fixture(scope="module")
def val_clips(speech_dir):
    val = set(load_split(KWS_SPLIT)["speakers"]["val"])
    return lambda word: [p for p in sorted((speech_dir / word).glob("*.wav")) if speaker_of(p) in val]


def _stream(recognizer, clip, k):
    audio = np.concatenate([np.zeros(LEAD, np.int16), clip, np.zeros(TAIL, np.int16)])
    endpointer = Endpointer(recognizer.vad, early_fire_frames=k)
    listener = VoiceListener(recognizer, SimClock())
    out = []
    for i in range(0, len(audio), 1024):
        for u in endpointer.feed(audio[i:i + 1024], (i + 1024) / SAMPLE_RATE):
            command = listener.hear(u)
            out.append((u, command))
    return out


def test_a_real_stop_fires_before_the_hangover_and_once(default_recognizer, val_clips):
    for path in val_clips("stop")[:10]:
        clip = read_wav(path)
        off = _stream(default_recognizer, clip, 0)
        if [c.word for _, c in off if c] != ["stop"]:
            continue                       # a clip the endpointed path does not hear as stop
        on = _stream(default_recognizer, clip, K)
        heard = [(u, c) for u, c in on if c is not None]
        assert len(heard) == 1                                  # once, never again at the endpoint
        # k = 0 cut exactly the endpointed utterance, which k = K cuts too
        assert [u.partial for u, _ in off] == [False]
        assert [(u.samples.tobytes(), u.t_end) for u, _ in off] == \
            [(u.samples.tobytes(), u.t_end) for u, _ in on if not u.partial]
        (u, c), = heard
        if not u.partial:
            continue                       # the partial was rejected here: the endpoint heard it
        endpoint = off[0][0]
        assert c.word == "stop" and u.key == endpoint.key
        # at least the hangover less K frames early (more where the early level, 0.7, ends the
        # word before the VAD's 0.5 does)
        assert endpoint.t_end - u.t_end >= (9 - K) * FRAME / SAMPLE_RATE - 1e-9
        return
    pytest.fail("no development stop clip of 10 fired early")
