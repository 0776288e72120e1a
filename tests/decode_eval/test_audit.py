"""The confound audit: it flags a decoder that reads an eye signal and clears one that reads the brain."""
import json

import mne
import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.decode.evaluation import audit
from brave_sim.decode.evaluation.datasets import TrialSet
from brave_sim.interfaces import CYTON_DAISY_CHANNELS

EVENTS = "T1=left,T2=right"
SFREQ = 125.0


def _trials(source: str, n_subjects=4, n_trials=40, seed=0) -> TrialSet:
    """Synthetic trials 0.6 s before to 4 s after the cue: the class shows as a saccade-like step
    on the ocular channels in the first 0.6 s (`source="eyes"`), or as 10 Hz power lateralised
    over C3/C4 from 1 s on (`source="brain"`)."""
    rng = np.random.default_rng(seed)
    names = CYTON_DAISY_CHANNELS
    n = int(4.6 * SFREQ)
    t = np.arange(n) / SFREQ - 0.6
    data, labels, subjects = [], [], []
    for s in range(n_subjects):
        for k in range(n_trials):
            label = ("left", "right")[k % 2]
            x = rng.normal(0, 5, (len(names), n))
            if source == "eyes":  # the saccade shows most on the side it goes to
                near, far = (("F7", "Fp1"), ("F8", "Fp2")) if label == "left" else (("F8", "Fp2"), ("F7", "Fp1"))
                step = 40 * np.sin(2 * np.pi * 3 * t) * ((t > 0.1) & (t < 0.6))
                for ch, gain in zip(near + far, (1.0, 0.6, -0.15, -0.1)):
                    x[names.index(ch)] += gain * step
            else:
                burst = 12 * np.sin(2 * np.pi * 10 * t + rng.uniform(0, 2 * np.pi)) * (t > 1.0)
                x[names.index("C4" if label == "left" else "C3")] += burst
            data.append(x)
            labels.append(label)
            subjects.append(f"S{s:03d}")
    return TrialSet(np.asarray(data, np.float32), np.asarray(labels, dtype=object),
                    np.asarray(subjects, dtype=object), np.asarray(subjects, dtype=object), names, SFREQ,
                    ("left", "right"))


def _run(source: str):
    from brave_sim.decode.evaluation.evaluate import default_model_factories, evaluate

    full = _trials(source)
    factories = {"ts_lr": default_model_factories()["ts_lr"]}

    def load(inp):
        if inp.band == audit.SLOW_BAND:  # the same trials, as a 0.5-4 Hz input would see them
            return audit.crop(full, 0.0, 4.0, -0.6), None
        if inp.eog == "regress":
            keep = [c for c in full.ch_names if c not in audit.OCULAR]
            return audit.subset_channels(audit.crop(full, 0.0, 4.0, -0.6), keep), None
        return full, None

    def score(trials, n_train, chosen, window):
        return evaluate(trials, chosen, protocol="loso", n_folds=2, seed=0, window=window or trials.data.shape[2],
                        step=window or trials.data.shape[2], align="euclidean", tsne_max_points=0, log=lambda m: None)

    loaded = (audit.crop(full, 0.0, 4.0, -0.6), None)
    return audit.run_audit(score, load, audit.Input(), loaded, factories, log=lambda m: None)


def test_a_decoder_of_the_eyes_is_flagged():
    result, settings = _run("eyes")
    entry = result["ts_lr"]
    assert entry["ocular_only"]["accuracy"] > 0.8
    curve = entry["time"]
    assert curve["ocular"][1] > 0.8          # 0-0.6 s: the saccade
    assert curve["ocular"][0] < 0.7          # before the cue: nothing
    assert entry["reads_eyes"] is True and entry["brain_only"] is False
    assert settings["ocular_channels"] == ["Fp1", "Fp2", "F7", "F8"]


def test_a_decoder_of_the_brain_is_cleared():
    result, _ = _run("brain")
    entry = result["ts_lr"]
    assert entry["ocular_only"]["accuracy"] <= audit.OCULAR_LIMIT + 0.1
    assert max(entry["time"]["ocular"]) <= audit.OCULAR_LIMIT + 0.1
    assert entry["time"]["all"][4] > 0.8      # 2.4-4 s: the lateralised rhythm
    assert entry["eog_regressed"]["accuracy"] > 0.8


def test_ocular_channels_fall_back_to_frontal_ones_and_say_so():
    assert audit.ocular_channels(CYTON_DAISY_CHANNELS) == (("Fp1", "Fp2", "F7", "F8"), "ocular")
    openbci = ("Pz", "Cz", "T6", "T4", "F8", "P4", "C4", "F4", "Fz", "T5", "T3", "F7", "P3", "C3", "F3")
    found, kind = audit.ocular_channels(openbci)
    assert kind == "ocular" and found == ("F7", "F8")
    assert audit.ocular_channels(("C3", "Cz", "C4")) == ((), "none")
    assert audit.ocular_channels(("AF3", "C3", "C4")) == (("AF3",), "frontal")


def test_regressing_the_eog_removes_an_eye_signal_from_the_other_channels():
    rng = np.random.default_rng(1)
    n = 4000
    eye = np.cumsum(rng.normal(0, 1, n))
    names = list(CYTON_DAISY_CHANNELS)
    data = rng.normal(0, 1, (len(names), n))
    for ch, gain in (("F7", 3.0), ("F8", -3.0), ("F3", 1.5), ("C3", 0.7), ("Fp1", 2.0), ("Fp2", 1.0)):
        data[names.index(ch)] += gain * eye
    raw = mne.io.RawArray(data * 1e-6, mne.create_info(names, SFREQ, "eeg"), verbose="error")
    audit.regress_eog(raw)
    assert set(raw.ch_names) == set(names) - set(audit.OCULAR)
    cleaned = raw.get_data() * 1e6
    for ch in ("F3", "C3"):
        r = np.corrcoef(cleaned[raw.ch_names.index(ch)], eye)[0, 1]
        assert abs(r) < 0.1, ch


def test_brave_eval_writes_the_audit_beside_each_model(data_dir, tmp_path, capsys):
    files = [str(data_dir / f"eeg/eegmmidb16/{s}/{s}R04.edf") for s in ("S002", "S003", "S004")]
    code = main(["eval", "--train", *files, "--events", EVENTS, "--out", str(tmp_path), "--models", "ts_lr",
                 "--folds", "3", "--quiet"])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    entry = results["audit"]["ts_lr"]
    for part in ("ocular_only", "below_4hz", "eog_regressed"):
        assert 0.0 <= entry[part]["accuracy"] <= 1.0
    assert len(entry["time"]["all"]) == len(entry["time"]["ocular"]) == len(audit.TIME_WINDOWS)
    assert entry["reads_eyes"] in (True, False)
    assert "ts_lr     audit:" in capsys.readouterr().out


def test_picked_channels_without_the_eyes_still_get_the_ocular_control(data_dir, tmp_path):
    files = [str(data_dir / f"eeg/eegmmidb16/{s}/{s}R04.edf") for s in ("S002", "S003")]
    code = main(["eval", "--train", *files, "--events", EVENTS, "--out", str(tmp_path), "--models", "ts_lr",
                 "--channels", "C3,C4,P3,P4,O1,O2,T7,T8", "--folds", "2", "--audit", "ocular_only", "--quiet"])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["audit_settings"]["ocular_channels"] == ["Fp1", "Fp2", "F7", "F8"]
    assert 0.0 <= results["audit"]["ts_lr"]["ocular_only"]["accuracy"] <= 1.0


def _central_only_recordings(folder, n_subjects=2, n_trials=16):
    names = ["C3", "Cz", "C4", "P3", "Pz", "P4", "O1", "O2"]
    rng = np.random.default_rng(3)
    paths = []
    for s in range(n_subjects):
        n = int((n_trials * 6 + 4) * SFREQ)
        raw = mne.io.RawArray(rng.normal(0, 10e-6, (len(names), n)), mne.create_info(names, SFREQ, "eeg"),
                              verbose="error")
        onsets = 2.0 + 6.0 * np.arange(n_trials)
        raw.set_annotations(mne.Annotations(onsets, 4.0, ["T1", "T2"] * (n_trials // 2)))
        path = folder / f"S{s + 10:03d}_raw.fif"
        raw.save(path, verbose="error")
        paths.append(str(path))
    return paths


def test_an_audit_on_a_montage_without_ocular_channels_says_so_and_goes_on(tmp_path, capsys):
    files = _central_only_recordings(tmp_path)
    code = main(["eval", "--train", *files, "--events", EVENTS, "--out", str(tmp_path / "out"), "--models",
                 "ts_lr", "--channels", "file", "--folds", "2", "--audit", "ocular_only,eog_regressed,time",
                 "--quiet"])
    assert code == 0
    results = json.loads((tmp_path / "out/results.json").read_text())
    assert results["models"]["ts_lr"]["available"]
    notes = results["audit_settings"]["notes"]
    assert any("ocular controls were not run" in n for n in notes) and any("EOG" in n for n in notes)
    assert results["audit"]["ts_lr"]["reads_eyes"] is None
    assert "audit: no ocular" in capsys.readouterr().out


@pytest.mark.parametrize("bad", ["ocular", "none,time"])
def test_an_unknown_audit_part_is_one_sentence(data_dir, tmp_path, capsys, bad):
    code = main(["eval", "--train", str(data_dir / "eeg/eegmmidb16/S002/S002R04.edf"), "--events", EVENTS,
                 "--out", str(tmp_path), "--models", "ts_lr", "--audit", bad])
    assert code == 2
    assert "--audit" in capsys.readouterr().err


def _recording_with_eyes(seed=2, seconds=90.0):
    """16 Cyton channels: independent brain-like sources mixed at random, plus a saccade-like
    ocular source (steps every ~1 s) strongest on F7/F8 and Fp1/Fp2 and spread to F3, F4, C3."""
    rng = np.random.default_rng(seed)
    names = list(CYTON_DAISY_CHANNELS)
    n = int(seconds * SFREQ)
    sources = rng.laplace(0, 5, (12, n))
    data = rng.normal(0, 5, (len(names), len(sources))) @ sources / 4 + rng.normal(0, 1, (len(names), n))
    jumps = np.repeat(rng.normal(0, 60, int(seconds) + 1), int(SFREQ))[:n]
    eye = np.convolve(jumps, np.ones(5) / 5, mode="same")
    for ch, gain in (("F7", 1.0), ("F8", -1.0), ("Fp1", 0.7), ("Fp2", -0.5), ("F3", 0.4), ("F4", -0.4),
                     ("C3", 0.2)):
        data[names.index(ch)] += gain * eye
    return mne.io.RawArray(data * 1e-6, mne.create_info(names, SFREQ, "eeg"), verbose="error"), eye


def test_ica_removes_an_injected_ocular_source_and_keeps_every_channel():
    raw, eye = _recording_with_eyes()
    before = raw.get_data() * 1e6
    removed = audit.remove_ocular_ica(raw)
    assert removed
    assert raw.ch_names == list(CYTON_DAISY_CHANNELS)
    cleaned = raw.get_data() * 1e6
    for ch in ("F7", "F8", "F3", "C3"):
        i = raw.ch_names.index(ch)
        assert abs(np.corrcoef(before[i], eye)[0, 1]) > 0.3, ch
        assert abs(np.corrcoef(cleaned[i], eye)[0, 1]) < 0.1, ch


def test_eval_eog_ica_on_a_montage_without_the_eog_pairs_is_one_sentence(tmp_path, capsys):
    files = _central_only_recordings(tmp_path)
    code = main(["eval", "--train", *files, "--events", EVENTS, "--out", str(tmp_path / "out"), "--models",
                 "ts_lr", "--channels", "file", "--folds", "2", "--eog", "ica", "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert "--eog ica needs the EOG derivations F7-F8 or Fp1-Fp2" in err and len(err.splitlines()) == 1


def test_an_ica_run_is_audited_on_its_cleaned_ocular_channels():
    full = _trials("brain")
    asked = []

    def load(inp):
        asked.append(inp)
        return full, None

    def score(trials, n_train, chosen, window):
        return {"models": {name: {"accuracy": 0.5, "balanced_accuracy": 0.5, "trial_accuracy": 0.5,
                                  "per_subject_trial": {}} for name in chosen}}

    loaded = (audit.crop(full, 0.0, 4.0, -0.6), None)
    _, settings = audit.run_audit(score, load, audit.Input(eog="ica"), loaded, {"ts_lr": None},
                                  parts=("ocular_only", "time"), log=lambda m: None)
    assert settings["ocular_input"] == "ica_cleaned"
    assert asked and all(inp.eog == "ica" for inp in asked)
