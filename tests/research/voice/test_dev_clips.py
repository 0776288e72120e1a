"""Round 9's development rows: only the test folder's train/val speakers, never a test speaker,
a reserved enrolment word or noise; on/off and other words as `_unknown_`."""
from brave_sim.voice.dataset import UNKNOWN
from research.voice.dev_clips import list_dev_clips
from research.voice.sc_clips import RESERVED


def _touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")


def test_lists_train_and_val_speakers_only(tmp_path):
    split = {"speakers": {"train": ["0000000a"], "val": ["0000000b"], "test": ["0000000c"]}}
    names = ["up/0000000a_nohash_0.wav", "off/0000000a_nohash_0.wav", "_unknown_/wow_0000000a_nohash_0.wav",
             "_unknown_/happy_0000000a_nohash_0.wav", "on/0000000b_nohash_0.wav", "yes/0000000b_nohash_1.wav",
             "up/0000000c_nohash_0.wav", "off/0000000c_nohash_0.wav", "_unknown_/wow_0000000c_nohash_0.wav",
             "up/0000000d_nohash_0.wav", "_silence_/noise.wav"]
    for n in names:
        _touch(tmp_path / n)
    got = sorted((c.speaker, c.label, c.word, c.split) for c in list_dev_clips(tmp_path, split, {"up", "yes"}))
    assert got == [("0000000a", UNKNOWN, "off", "training"), ("0000000a", UNKNOWN, "wow", "training"),
                   ("0000000a", "up", "up", "training"),
                   ("0000000b", UNKNOWN, "on", "validation"), ("0000000b", "yes", "yes", "validation")]
    assert "happy" in RESERVED
