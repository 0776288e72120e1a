"""TrainOptions: `brave train`'s options and a session's --train-options give the same settings."""
import argparse

import pytest

from brave_sim.decode.cli import add_training_options, train_options
from brave_sim.decode.train_settings import TrainOptions, TrainSettings
from brave_sim.errors import BraveError


def _cli(*argv):
    p = argparse.ArgumentParser()
    add_training_options(p)
    return train_options(p.parse_args(["--out", "-", *argv]))


def test_the_defaults_are_brave_trains():
    assert _cli() == TrainOptions()
    s = TrainOptions().settings()
    assert s == TrainSettings(band=(8.0, 30.0), notch=50.0, ica=True, window=150, step=25,
                              tmin=0.5, ensemble={"members": ("lstm", "cnn", "rf"), "epochs": 30,
                                                  "align": None, "random_state": 0})


def test_the_command_line_and_the_words_build_the_same_settings():
    cli = _cli("--epochs", "3", "--members", "rf,cnn", "--no-ica", "--band", "7,31", "--notch", "0",
               "--val-fraction", "0.2", "--patience", "2", "--stack-cv", "subject", "--seed", "4")
    words = TrainOptions.parse("epochs=3 members=rf,cnn ica=false band=7,31 notch=0 "
                               "val-fraction=0.2 patience=2 stack_cv=subject seed=4")
    assert cli == words
    s = words.settings()
    assert s.band == (7.0, 31.0) and s.notch is None and s.ica is False
    assert s.ensemble == {"members": ("rf", "cnn"), "epochs": 3, "align": None, "random_state": 4,
                          "val_fraction": 0.2, "patience": 2, "stack_cv": "subject"}


@pytest.mark.parametrize("words, says", [
    ("epoks=3", "epoks is not one of"), ("members=foo", "must name some of"),
    ("members=ts", "ts only beside another member"), ("band=30,8", "0 < LOW < HIGH"),
    ("band=8", "is not LOW,HIGH"), ("window=8", "window (>= 16)"), ("epochs=x", "epochs:"),
    ("val_fraction=0.6", "val_fraction must be in"), ("epochs", "is not NAME=VALUE"),
    ("align=riemann", "align:")])
def test_a_bad_option_is_one_sentence(words, says):
    with pytest.raises(BraveError, match=None) as exc:
        TrainOptions.parse(words)
    assert says in str(exc.value) and "\n" not in str(exc.value)


def test_the_command_line_names_its_flags():
    with pytest.raises(BraveError) as exc:
        _cli("--val-fraction", "0.7")
    assert "--val-fraction must be in" in str(exc.value)
