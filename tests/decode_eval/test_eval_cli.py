"""`brave eval` end to end on one small real recording set, and its one-sentence errors."""
import json

import matplotlib.image as mpimg
import pytest

from brave_sim.cli import main

EVENTS = "T1=left,T2=right"
TINY = ["--set", "ensemble.epochs=1", "--set", "ensemble.n_estimators=10", "--set", "ensemble.cv=2",
        "--set", "lstm.epochs=1", "--set", "cnn.epochs=1", "--set", "rf.n_estimators=10",
        "--set", "eegnet.epochs=1"]
#: The defaults before the headline configuration became brave eval's own (round 8, issue 15).
EARLIER = ["--protocol", "within", "--window", "150", "--step", "25", "--align", "none",
           "--val-fraction", "0", "--stack-cv", "trial", "--stack-folds", "4"]


@pytest.fixture(scope="module")
def eval_run(data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    code = main(["eval", "--audit", "none", "--train", str(data_dir / "eeg/eegmmidb16/S002"), "--events", EVENTS, "--out", str(out),
                 *EARLIER, "--folds", "2", "--step", "75", "--sweep", "100,150", "--sweep-folds", "1",
                 "--tsne-points", "120", *TINY])
    return code, out


def test_results_json_holds_every_model(eval_run):
    code, out = eval_run
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert set(results["models"]) == {"ensemble", "lstm", "cnn", "rf", "eegnet", "csp_lda", "ts_lr"}
    for name, entry in results["models"].items():
        assert entry["available"], name
        assert 0.0 <= entry["accuracy"] <= 1.0
        assert {"balanced_accuracy", "kappa", "confusion", "per_fold", "trial_accuracy"} <= set(entry)
        assert sum(map(sum, entry["confusion"])) == entry["n_windows"] == results["n_windows"]
        assert [f["fold"] for f in entry["per_fold"]] == ["S002/fold0", "S002/fold1"]
    assert results["classes"] == ["left", "right"]
    assert set(results["sweep"]) == set(results["models"])
    assert set(results["sweep"]["ts_lr"]) == {"100", "150"}


def test_plots_are_written(eval_run):
    _, out = eval_run
    for name in ("confusion.png", "tsne.png", "sweep.png"):
        image = mpimg.imread(out / name)
        assert image.shape[0] > 100 and image.shape[1] > 100, name


def test_holdout_run_on_other_recordings(data_dir, tmp_path):
    subject = data_dir / "eeg/eegmmidb16/S002"
    code = main(["eval", "--audit", "none", "--train", str(subject / "S002R04.edf"), str(subject / "S002R08.edf"),
                 "--test", str(subject / "S002R12.edf"), "--events", EVENTS, "--out", str(tmp_path),
                 "--models", "csp_lda,ts_lr", "--sweep", "none", "--tsne-points", "0"])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["protocol"] == "holdout" and results["folds"][0]["n_test_trials"] == 15
    assert not (tmp_path / "tsne.png").exists()


@pytest.mark.parametrize("bad, message", [
    (["--train", "/no/such/file.edf"], "does not exist"),
    (["--events", "T1"], "at least two"),
    (["--events", "T1=left,T1=right"], "twice"),
    (["--events", "X7=left,X8=right"], "none of the events"),
    (["--models", "csp_lda,magic"], "unknown models"),
    (["--set", "lstm.epochs"], "MODEL.PARAM=VALUE"),
    (["--set", "cnn.epochs=2"], "not in --models"),
    (["--band", "30,8"], "0 < LO < HI"),
    (["--folds", "1"], "at least 2"),
    (["--protocol", "loso"], "at least two subjects"),
    (["--test", "SAME"], "both --train and --test"),
    (["--models", "eegnet", "--protocol", "within", "--folds", "2", "--window", "20", "--step", "20",
      "--val-fraction", "0"],
     "too short for EEGNet"),
])
def test_bad_input_is_one_sentence_and_exit_2(data_dir, tmp_path, capsys, bad, message):
    recording = str(data_dir / "eeg/eegmmidb16/S002/S002R04.edf")
    args = {"--train": [recording], "--events": [EVENTS], "--out": [str(tmp_path)],
            "--models": ["csp_lda,ts_lr"], "--sweep": ["none"]}
    for i in range(0, len(bad), 2):
        args[bad[i]] = [recording if v == "SAME" else v for v in bad[i + 1:i + 2]]
    argv = ["eval", "--audit", "none"] + [tok for key, vals in args.items() for tok in (key, *vals)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len([line for line in err.strip().splitlines() if not line.startswith(("[brave eval]", "[eval "))]) == 1


def test_ica_option_fits_on_training_windows(data_dir, tmp_path):
    code = main(["eval", "--audit", "none", "--train", str(data_dir / "eeg/eegmmidb16/S002/S002R04.edf"), "--events", EVENTS,
                 "--out", str(tmp_path), *EARLIER, "--folds", "2", "--band", "1,40", "--ica", "--models", "csp_lda",
                 "--sweep", "none", "--tsne-points", "50"])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["arguments"]["ica"] is True and results["models"]["csp_lda"]["available"]


def test_loso_on_synthetic_fif_sessions(tmp_path):
    """FIF files as `brave synth` writes them (one per subject), three classes, leave-subject-out."""
    from brave_sim.eeg.synthetic import make_cohort, synthesize_session

    data = tmp_path / "synth"
    data.mkdir()
    for subject in make_cohort(3, seed=0):
        raw = synthesize_session(subject, 6, ("left", "right", "idle"), seed=subject.subject_id)
        raw.save(data / f"S{subject.subject_id:03d}_raw.fif", verbose="error")
    out = tmp_path / "out"
    code = main(["eval", "--audit", "none", "--train", str(data), "--events", "left=left,right=right,idle=idle", "--out", str(out),
                 "--protocol", "loso", "--align", "euclidean", "--models", "csp_lda,ts_lr", "--sweep", "none",
                 "--tsne-points", "0"])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert results["n_folds"] == 3 and len(results["subjects"]) == 3
    assert sorted(results["classes"]) == ["idle", "left", "right"]
    assert len(results["models"]["ts_lr"]["confusion"]) == 3
    for fold in results["models"]["ts_lr"]["per_fold"]:
        assert fold["fold"] in results["subjects"]


def test_defaults_are_the_headline_configuration():
    """README, EEGMMIDB 49 subjects, unseen subjects (research/decoder/run_evaluations.sh loso_trial_es)."""
    from brave_sim.cli import build_parser
    from brave_sim.decode.evaluation.cli import ensemble_settings

    from brave_sim.decode.evaluation.cli import resolve_windows

    args = build_parser().parse_args(["eval", "--audit", "none", "--train", "x.edf", "--events", EVENTS, "--out", "o"])
    resolve_windows(args)
    # brain-only input (issue 22's rule, round 2, candidate F): 1.5-4.0 s after the cue, one window
    assert (args.tmin, args.tmax, args.band) == (1.5, 4.0, "8,30")
    assert (args.protocol, args.folds, args.align, args.window, args.step) == ("loso", 5, "euclidean", 312, 312)
    assert (args.sweep, args.tsne_points, args.models) == ("none", 0, "ensemble,lstm,cnn,rf,eegnet,csp_lda,ts_lr")
    assert ensemble_settings(args) == {"cv": 3, "stack_cv": "subject", "val_fraction": 0.2, "patience": 6}


@pytest.fixture(scope="module")
def three_subjects(data_dir):
    return [str(data_dir / f"eeg/eegmmidb16/{s}/{s}R04.edf") for s in ("S002", "S003", "S004")]


def test_a_default_run_shows_progress_lines_with_unit_counts(three_subjects, tmp_path, capsys):
    code = main(["eval", "--audit", "none", "--train", *three_subjects, "--events", EVENTS, "--out", str(tmp_path),
                 "--models", "ensemble,cnn,ts_lr", "--folds", "3", "--set", "ensemble.epochs=1",
                 "--set", "ensemble.n_estimators=10"])
    assert code == 0
    captured = capsys.readouterr()
    assert "\r" not in captured.err
    progress = [line for line in captured.err.splitlines() if line.startswith("[brave eval]")]
    assert any("reading recordings: 3/3" in line for line in progress)
    assert any("3 folds x 3 models: 9/9" in line and "done in" in line for line in progress)
    assert "[brave" not in captured.out and "ts_lr     accuracy" in captured.out
    results = json.loads((tmp_path / "results.json").read_text())
    assert (results["protocol"], results["window"], results["align"]) == ("loso", 312, "euclidean")
    assert results["model_params"]["ensemble"]["stack_cv"] == "subject"
    training = results["models"]["ensemble"]["per_fold"][0]["training"]
    assert training["final"]["cnn"]["val_by"] == "trial"   # early stopping on (2) training subjects' trials


def test_quiet_shows_no_progress(three_subjects, tmp_path, capsys):
    code = main(["eval", "--audit", "none", "--train", *three_subjects, "--events", EVENTS, "--out", str(tmp_path),
                 "--models", "ts_lr", "--quiet"])
    assert code == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert "ts_lr     accuracy" in captured.out
