"""`brave synth`, `brave stream` and the shipped lead field."""
import json
import uuid

import mne
import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.eeg.leadfield import CACHE, compute_lead_field, cyton_lead_field


def test_synth_writes_one_fif_per_subject(tmp_path):
    rc = main(["synth", "--subjects", "2", "--trials", "3", "--classes", "left,right",
               "--artifacts", "blink,line", "--confound", "blink:left", "--seed", "4",
               "--out", str(tmp_path)])
    assert rc == 0
    files = sorted(tmp_path.glob("*_raw.fif"))
    assert [f.name for f in files] == ["sub-00_synthetic_raw.fif", "sub-01_synthetic_raw.fif"]
    raw = mne.io.read_raw_fif(files[1], verbose="error")
    desc = list(raw.annotations.description)
    assert sorted(desc) == ["left"] * 3 + ["right"] * 3 and raw.info["sfreq"] == 125
    meta = json.loads((tmp_path / "cohort.json").read_text())
    assert meta["artifacts"]["confound"] == "blink" and len(meta["subjects"]) == 2
    a = mne.io.read_raw_fif(files[0], verbose="error").get_data()
    main(["synth", "--subjects", "1", "--trials", "3", "--classes", "left,right", "--artifacts",
          "blink,line", "--confound", "blink:left", "--seed", "4", "--out", str(tmp_path / "again")])
    b = mne.io.read_raw_fif(tmp_path / "again" / "sub-00_synthetic_raw.fif", verbose="error").get_data()
    assert np.array_equal(a, b)  # seeded: the same data set again


@pytest.mark.parametrize("argv, sentence", [
    (["synth", "--classes", "up", "--out", "X"], "classes must come from"),
    (["synth", "--artifacts", "sneeze", "--out", "X"], "unknown artifact sneeze"),
    (["synth", "--confound", "blink:left", "--out", "X"], "needs --artifacts"),
    (["synth", "--line-hz", "55", "--artifacts", "line", "--out", "X"], "50 or 60"),
    (["stream", "--source", "lsl9"], "unknown EEG source"),
    (["stream", "--source", "synthetic", "--serial-port", "/dev/ttyUSB0"], "brainflow sources only"),
])
def test_bad_input_is_one_sentence(argv, sentence, capsys, tmp_path):
    argv = [a if a != "X" else str(tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert sentence in err and len(err.splitlines()) == 1 and "Traceback" not in err


def _eeg_parser():
    import argparse

    from brave_sim.eeg import cli

    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    return parser


def test_stream_publishes_eeg_and_markers(capsys):
    """`brave stream` in a thread of this process (LSL resolves it on the loopback).

    It streams for 8 s so that resolving both streams and opening the inlets (a second on an
    idle host, several on a busy one) leaves markers still to come."""
    import threading

    import pylsl

    name = f"brave-cli-{uuid.uuid4().hex[:8]}"
    args = _eeg_parser().parse_args(["stream", "--source", "synthetic", "--name", name,
                                     "--duration", "8", "--rest-s", "0.5", "--trial-s", "0.5"])
    result = {}
    th = threading.Thread(target=lambda: result.setdefault("rc", args.func(args)))
    th.start()
    try:
        eeg = pylsl.resolve_byprop("name", name, 1, 10)
        marks = pylsl.resolve_byprop("name", f"{name}-markers", 1, 10)
        assert eeg and marks
        info = pylsl.StreamInlet(eeg[0]).info(5)
        assert info.type() == "EEG" and info.channel_count() == 16
        ch = info.desc().child("channels").child("channel")
        assert ch.child_value("label") == "Fp1" and ch.child_value("unit") == "microvolts"
        inlet = pylsl.StreamInlet(marks[0])
        got = []
        for _ in range(40):
            s, _ = inlet.pull_sample(timeout=0.2)
            if s:
                got.append(s[0])
            if len(got) >= 2:
                break
        assert got and all(g == "rest" or g.startswith("cue:") for g in got)
    finally:
        th.join(30)
    assert result.get("rc") == 0 and "sent" in capsys.readouterr().out


def test_shipped_lead_field_is_the_mne_forward_model():
    assert CACHE.exists()
    fresh = compute_lead_field()
    cached = cyton_lead_field()
    assert cached.labels == fresh.labels and cached.ch_names == fresh.ch_names
    # The geometry (sphere fit by least squares, sources placed from it) to a tenth of a mm.
    assert np.allclose(cached.r0, fresh.r0, rtol=0, atol=1e-4)
    assert abs(cached.radius - fresh.radius) < 1e-4
    assert np.allclose(cached.positions, fresh.positions, rtol=0, atol=1e-4)
    # The gains to the resolution of MNE's own fit, not to one CPU's digits: the Berg-Scherg
    # parameters come from scipy's COBYLA with rhoend=1e-4, whose path depends on the BLAS, so
    # another x86_64 machine gets gains ~1e-4 apart (moving the fitted mu by 3e-4 moves them by
    # at most 1.5e-4, relative Frobenius). A 1e-3 bound is ~10x that, and ~170x below the
    # smallest change of geometry the generator makes (an 8 mm source jitter moves a column by
    # 17%); each topography (a source and orientation's column, average reference) must also
    # keep its shape, correlation > 0.9999 (a mu shift of 3e-4 leaves 1 - r < 1e-7).
    g_fresh = fresh.gains.reshape(len(fresh.ch_names), -1)
    g_cached = cached.gains.reshape(len(cached.ch_names), -1)
    assert np.linalg.norm(g_cached - g_fresh) / np.linalg.norm(g_fresh) < 1e-3
    a, b = g_cached - g_cached.mean(0), g_fresh - g_fresh.mean(0)
    r = (a * b).sum(0) / (np.linalg.norm(a, axis=0) * np.linalg.norm(b, axis=0))
    assert r.min() > 0.9999
    # physics sanity: a radial dipole under C3 is seen most at C3
    i = cached.index("motor_left/0")
    g = np.abs(cached.gains[:, i] @ cached.radial(i))
    assert cached.ch_names[int(np.argmax(g))] == "C3"
