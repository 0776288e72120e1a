"""SessionOptions: unset options are None, and session.json files with the old sentinels load."""
from brave_sim.session.folder import SessionFolder
from brave_sim.session.options import COHORT_BUNDLE, DEFAULT_SCENARIO, SessionOptions

#: the options block `brave session new` wrote before the options were typed (all defaults)
OLD = {"seed": 0, "subject": 0, "check_seconds": 10.0, "accept_no_go": False, "trials": 10,
       "trial_s": 4.0, "rest_s": 2.0, "cues": "terminal", "cue_wait_s": 60.0, "lsl_markers": True,
       "classes": "", "cohort": "", "adapt": "recentre_meta", "train_options": "",
       "operating_trials": 10, "rest_false": 0.05, "voice_words": "", "voice_clips": "",
       "mic": False, "takes": 5, "scenario": "", "backend": "sim", "port": "", "run_seed": -1,
       "timeout_s": 0.0}


def _folder(tmp_path, options):
    return SessionFolder.create("ana", source="synthetic", ch_names=["C3", "C4"], sfreq=125.0,
                                root=tmp_path, extra={"options": options})


def test_an_old_session_json_reads_its_sentinels_as_unset(tmp_path):
    opts = SessionOptions.of(SessionFolder.open(_folder(tmp_path, OLD).name, tmp_path))
    assert opts == SessionOptions()
    for key in ("classes", "cohort", "train_options", "voice_words", "voice_clips", "scenario",
                "port", "run_seed", "timeout_s"):
        assert getattr(opts, key) is None, key
    assert opts.cohort_bundle == COHORT_BUNDLE and opts.scenario_file == DEFAULT_SCENARIO


def test_an_old_no_cohort_and_set_values_keep_their_meaning(tmp_path):
    old = dict(OLD, cohort="none", run_seed=7, timeout_s=30.0, port="/dev/ttyACM0", classes="left,right")
    opts = SessionOptions.of(_folder(tmp_path, old))
    assert opts.from_scratch and opts.cohort is None and opts.cohort_bundle is None
    assert (opts.run_seed, opts.timeout_s, opts.port, opts.classes) == (7, 30.0, "/dev/ttyACM0", "left,right")


def test_stored_options_round_trip_and_a_cohort_given_later_wins(tmp_path):
    opts = SessionOptions(cohort="none", trials=3)  # as `--cohort none` on the command line
    assert opts.from_scratch and opts.stored()["run_seed"] is None
    folder = _folder(tmp_path, opts.stored())
    assert SessionOptions.of(folder) == opts
    later = SessionOptions.of(folder, cohort="my_cohort", trials=None)
    assert not later.from_scratch and str(later.cohort_bundle) == "my_cohort" and later.trials == 3
