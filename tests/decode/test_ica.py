"""ICA removes blinks from the frontal channels and leaves the mu ERD at C3/C4 alone."""
import numpy as np
from scipy.signal import butter, sosfiltfilt

from brave_sim.decode.models.ica import ArtifactICA
from brave_sim.interfaces import CYTON_DAISY_CHANNELS as CH, CYTON_DAISY_SFREQ as FS

FRONTAL = [CH.index(c) for c in ("Fp1", "Fp2")]
C3, C4 = CH.index("C3"), CH.index("C4")


def _calibration(seed=0, seconds=120):
    """A model of calibration EEG: independent sources mixed to 16 channels, mu with ERD at
    C3/C4 every other 4 s block, plus a blink source seen mostly at the front."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    t = np.arange(n) / FS
    sources = np.cumsum(rng.standard_normal((16, n)), axis=1) * 0.5
    sources = sosfiltfilt(butter(2, [1, 40], "bandpass", fs=FS, output="sos"), sources) * 3
    sources += 2 * rng.standard_normal((16, n))
    erd = (t // 4).astype(int) % 2 == 1
    mu = 12 * np.sin(2 * np.pi * 10 * t) * np.where(erd, 0.4, 1.0)
    mixing = 0.2 * rng.standard_normal((16, 16)) + np.eye(16)
    brain = mixing @ sources
    brain[C3] += mu
    brain[C4] += 0.8 * mu
    blink = np.zeros(n)
    for onset in rng.uniform(0, seconds - 1, size=seconds // 3):
        blink += 250 * np.exp(-0.5 * ((t - onset - 0.2) / 0.06) ** 2)
    pattern = np.full(16, 0.05)
    for name, w in (("Fp1", 1.0), ("Fp2", 1.0), ("F7", 0.6), ("F8", 0.6), ("F3", 0.5), ("F4", 0.5)):
        pattern[CH.index(name)] = w
    blinks = np.outer(pattern, blink)
    return brain, blinks, erd


def _erd(x, erd):
    mu = sosfiltfilt(butter(4, [8, 12], "bandpass", fs=FS, output="sos"), x)
    return 1 - (mu[erd] ** 2).mean() / (mu[~erd] ** 2).mean()


def test_blinks_lose_80_percent_of_frontal_energy_and_erd_is_kept():
    brain, blinks, erd = _calibration()
    ica = ArtifactICA(sfreq=FS, ch_names=CH).fit(brain + blinks)
    assert "eog" in ica.reasons_.values()
    M = ica.matrix_
    assert M.shape == (16, 16)
    before = (blinks[FRONTAL] ** 2).sum()
    after = ((M @ blinks)[FRONTAL] ** 2).sum()
    assert after <= 0.2 * before
    cleaned = ica.transform(brain + blinks)
    for ch in (C3, C4):
        assert abs(_erd(cleaned[ch], erd) - _erd(brain[ch], erd)) < 0.1 * _erd(brain[ch], erd)


def test_matrix_equals_mne_apply():
    brain, blinks, _ = _calibration(seed=1, seconds=60)
    ica = ArtifactICA(sfreq=FS, ch_names=CH, muscle=False).fit(brain + blinks)
    raw = ica._raw(brain + blinks)
    raw._data -= raw._data.mean(axis=1, keepdims=True)  # online data are band-passed: zero mean
    expected = ica.ica_.apply(raw.copy(), verbose="error").get_data() * 1e6
    # equal up to MNE re-adding its PCA mean (a few nV here)
    np.testing.assert_allclose(ica.matrix_ @ (raw.get_data() * 1e6), expected, atol=0.02)


def test_on_the_synthetic_generator_blinks_and_muscle_are_found():
    """The EEG package's generator: the same seed with and without artifacts differs only by them."""
    from brave_sim.eeg.artifacts import ArtifactConfig
    from brave_sim.eeg.synthetic import make_cohort, synthesize_session

    subject = make_cohort(1, seed=3)[0]
    arts = ArtifactConfig.from_names(["blink", "emg"])
    dirty = synthesize_session(subject, 5, seed=4, artifacts=arts)
    clean = synthesize_session(subject, 5, seed=4)
    artifact = (dirty.get_data() - clean.get_data()) * 1e6
    ica = ArtifactICA(sfreq=FS, ch_names=CH).fit(dirty)
    assert {"eog", "muscle"} <= set(ica.reasons_.values())
    blink_part = (ica.matrix_ @ artifact)[FRONTAL]
    assert (blink_part ** 2).sum() <= 0.2 * (artifact[FRONTAL] ** 2).sum()
    assert "muscle" not in ArtifactICA(sfreq=FS, ch_names=CH).fit(clean).reasons_.values()
