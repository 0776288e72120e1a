"""The validation-noise pool: only validation noise files, segments made within one fold each."""
import numpy as np

from brave_sim.voice.dataset import noise_part
from research.voice.noise_pool import GAINS_DB, MIX_GAINS_DB, make_segments, val_noise_files


def test_only_validation_noise_files(speech_dir):
    files = val_noise_files(speech_dir)
    assert files and all(noise_part(p) == "val" for p in files)
    assert all(p.parent.name == "_silence_" for p in files)


def test_segments_stay_within_their_fold_and_cover_offsets_gains_and_mixes(speech_dir):
    files = val_noise_files(speech_dir)[:5]
    seg = make_segments({0: files[:3], 1: files[3:]})
    n_ring = {0: 3 * 4 * len(GAINS_DB), 1: 2 * 4 * len(GAINS_DB)}
    n_mix = {0: 3 * len(MIX_GAINS_DB), 1: 1 * len(MIX_GAINS_DB)}
    folds = np.asarray(seg["fold"])
    for k in (0, 1):
        assert (folds == k).sum() == n_ring[k] + n_mix[k]
        names = {p.name for p in (files[:3] if k == 0 else files[3:])}
        for src in np.asarray(seg["source"])[folds == k]:
            used = {t.split("+")[0].split("@")[0] for part in src.split("|") for t in part.split("*")}
            assert used <= names           # never a file of another fold
    assert all(a.dtype == np.int16 and len(a) == 16000 for a in seg["audio"])
    # the 0 dB window at offset 0 is the file itself; +6 dB is about twice as loud (clipped)
    from brave_sim.voice._audio import read_wav
    src = list(seg["source"])
    first = read_wav(files[0])[:16000]
    at0 = seg["audio"][src.index(f"{files[0].name}+0.00s@+0dB")]
    np.testing.assert_array_equal(at0, first)
    loud = seg["audio"][src.index(f"{files[0].name}+0.00s@+6dB")].astype(float)
    quiet = np.abs(first.astype(float)) < 8000
    np.testing.assert_allclose(loud[quiet], first[quiet] * 10 ** (6 / 20), atol=1)


def test_clips_outside_the_training_folds_are_scored_but_never_fitted_on():
    """Round 7's variants without (b): the noise pool is scored out of fold, never learned from."""
    from research.voice.fusion_whisper_margin_cv import cross_validate_masked

    rng = np.random.default_rng(0)
    words, n_clips, n_f = ["up", "down", "stop"], 60, 4
    folders = [words[i % 3] for i in range(50)] + ["_silence_"] * 10
    X = rng.normal(size=(n_clips * 3, n_f))
    clip = np.repeat(np.arange(n_clips), 3)
    y = np.array([float(words[r % 3] == folders[clip[r]]) for r in range(len(X))])
    X[y == 1, 0] += 3.0                                  # the right word stands out on feature 0
    fold = np.arange(n_clips) % 5
    trainable = np.r_[np.ones(50, bool), np.zeros(10, bool)]
    bw, bp = cross_validate_masked(X, y, clip, fold, trainable, words, n_clips, 1.0, 1.0)
    assert np.mean([w == f for w, f in zip(bw[:50], folders[:50])]) > 0.9
    y2 = y.copy()
    y2[clip >= 50] = 1.0                                 # labels of untrainable clips cannot matter
    X2 = X.copy()
    X2[clip >= 50] *= 5
    bw2, bp2 = cross_validate_masked(X2, y2, clip, fold, trainable, words, n_clips, 1.0, 1.0)
    assert bw2[:50] == bw[:50] and np.allclose(bp2[:50], bp[:50])
    assert len(bp2) == n_clips and all(w is not None for w in bw2[50:])
