"""Small real data for the evaluation tests: two EEGMMIDB subjects, imagery runs."""
import pytest

from brave_sim.decode.evaluation.datasets import load_trials

EVENTS = "T1=left,T2=right"


@pytest.fixture(scope="session")
def two_subject_trials(data_dir):
    files = [data_dir / "eeg/eegmmidb16/S002/S002R04.edf", data_dir / "eeg/eegmmidb16/S002/S002R08.edf",
             data_dir / "eeg/eegmmidb16/S003/S003R04.edf", data_dir / "eeg/eegmmidb16/S003/S003R08.edf",
             data_dir / "eeg/eegmmidb16/S004/S004R04.edf"]
    return load_trials(files, EVENTS)
