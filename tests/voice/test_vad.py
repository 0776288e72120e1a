import numpy as np

from brave_sim.voice import SileroVAD, read_wav
from brave_sim.voice.listener import Endpointer


def test_vad_finds_speech_in_words_and_none_in_noise(speech_dir):
    vad = SileroVAD()
    words = sorted((speech_dir / "yes").glob("*.wav"))[:5] + sorted((speech_dir / "left").glob("*.wav"))[:5]
    found = [vad.trim(read_wav(p)) is not None for p in words]
    assert sum(found) >= 8  # a few Speech Commands clips are almost inaudible
    noise = sorted((speech_dir / "_silence_").glob("*.wav"))[:10]
    assert sum(vad.trim(read_wav(p)) is not None for p in noise) <= 1
    assert vad.trim(np.zeros(16000, np.int16)) is None


def test_vad_trims_to_the_speech(speech_dir):
    vad = SileroVAD()
    clip = read_wav(sorted((speech_dir / "stop").glob("*.wav"))[0])
    padded = np.concatenate([np.zeros(16000, np.int16), clip, np.zeros(16000, np.int16)])
    segs = vad.segments(padded)
    assert segs and segs[0].start >= 14000 and segs[-1].end <= 34000
    assert len(vad.frame_probabilities(padded)) == -(-len(padded) // 512)


def test_endpointer_cuts_a_stream_into_utterances(speech_dir):
    a = read_wav(sorted((speech_dir / "right").glob("*.wav"))[0])
    b = read_wav(sorted((speech_dir / "yes").glob("*.wav"))[0])
    gap = np.zeros(12000, np.int16)
    stream = np.concatenate([gap, a, gap, b, gap])
    ep = Endpointer()
    utts = []
    for i in range(0, len(stream), 1600):  # 100 ms blocks, as a microphone delivers them
        block = stream[i:i + 1600]
        utts += ep.feed(block, (i + len(block)) / 16000)
    utts += ep.flush(len(stream) / 16000)
    utts = [u for u in utts if not u.partial]  # the endpointed ones (early cuts: test_early_fire.py)
    assert len(utts) == 2
    assert utts[0].t_end < (12000 + 16000 + 12000) / 16000 < utts[1].t_end
