"""The session report's confound audit: the eyes, injected into a calibration, are flagged; a
calibration without them is not; a montage without ocular or frontal channels is a sentence."""
import numpy as np
import pytest

from brave_sim.session.calibration import record_calibration
from brave_sim.session.report import _Missing, calibration_audit


@pytest.fixture(scope="module")
def calibration():
    return record_calibration("synthetic", 10, seed=1003, subject=3, cohort_seed=7, log=lambda *a: None)


def with_saccades(raw, uv: float = 15.0):
    """The same recording with the eyes in it: from 0.2 s after each left/right cue to its end,
    a saccadic spike-potential burst (20 Hz) on the side the eyes turn to (F7, Fp1 for left; F8,
    Fp2 for right). CSP reads band power, so the class is in the power of the ocular channels."""
    out = raw.copy()
    data = out.get_data()
    sf = out.info["sfreq"]
    sides = {"left": {"F7": 1.0, "Fp1": 0.5}, "right": {"F8": 1.0, "Fp2": 0.5}}
    rng = np.random.default_rng(0)
    for onset, duration, label in zip(out.annotations.onset, out.annotations.duration, out.annotations.description):
        if label not in sides:
            continue
        a, b = int((onset + 0.2) * sf), int((onset + duration) * sf)
        t = np.arange(b - a) / sf
        burst = np.sin(2 * np.pi * 20.0 * t + rng.uniform(0, 2 * np.pi))
        for ch, g in sides[label].items():
            data[out.ch_names.index(ch), a:b] += g * uv * 1e-6 * burst
    out._data[:] = data
    return out


def test_a_calibration_whose_class_is_in_the_eyes_is_flagged(calibration):
    res = calibration_audit(with_saccades(calibration))
    assert res["reads_eyes"] and res["ocular_only"] > 0.8
    assert res["ocular_channels"] == ["Fp1", "Fp2", "F7", "F8"] and len(res["windows_s"]) >= 4


def test_the_synthetic_wearer_without_eyes_is_not_flagged(calibration):
    res = calibration_audit(calibration)
    assert not res["reads_eyes"] and res["ocular_max"] <= res["bound"]


def test_a_montage_without_ocular_or_frontal_channels_is_a_sentence(calibration):
    keep = [c for c in calibration.ch_names if c[0] in "COPT"]
    with pytest.raises(_Missing, match="cannot be audited"):
        calibration_audit(calibration.copy().pick(keep))
