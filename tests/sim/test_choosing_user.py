"""The choosing user (a model): imagines its cup's side, confirms its own, undoes any other."""
from types import SimpleNamespace

import numpy as np

from brave_sim.loop.voice_stage import VoiceStage
from brave_sim.record import EventLog
from brave_sim.sim.choosing_user import ChoosingUser
from brave_sim.sim.user import UserSettings
from brave_sim.voice.vocabulary import DEFAULT as VOCAB


class Screen:
    def __init__(self, **display):
        self.display = dict({"phase": "selecting", "in_play": (0, 1, 2, 3), "chosen": None, "stopped": False},
                            **display)


class Voice:
    def __init__(self):
        self.said = []

    def say(self, word, t):
        self.said.append((word, t))
        return t + 0.5


def user(target, screen, imagines=True, **settings):
    return ChoosingUser(target, screen, Voice(), UserSettings(reaction_delay_s=0.3, **settings), imagines)


def look(u, t):
    u.observe(SimpleNamespace(t=t))
    return u.act(t)


def test_it_imagines_the_side_of_the_half_that_holds_its_cup_once_it_has_seen_the_screen():
    screen = Screen()
    u = user(target=3, screen=screen)
    assert look(u, 0.0) == "idle"  # not seen yet (0.3 s late)
    assert look(u, 0.4) == "left"  # 3 is in the larger-yaw half (2, 3)
    screen.display["in_play"] = (2, 3)
    assert look(u, 0.5) == "left"  # still the old screen
    assert look(u, 0.9) == "left"  # (2, 3): 3 is the left one
    assert user(target=1, screen=Screen()).act(0.0) == "idle"
    u1 = user(target=1, screen=Screen())
    look(u1, 0.0)
    assert look(u1, 0.4) == "right"


def test_it_confirms_its_own_cup_undoes_another_and_repeats_after_its_patience():
    screen = Screen(phase="proposed", chosen=2)
    u = user(target=2, screen=screen, patience_s=2.0)
    look(u, 0.0)
    look(u, 0.4)
    assert u.voice.said == [("go", 0.4)]
    other = user(target=1, screen=Screen(phase="reach", chosen=2), patience_s=2.0)
    for t in (0.0, 0.4, 1.5, 2.5):
        look(other, t)
    assert [w for w, _ in other.voice.said] == ["no", "no"]  # again once 2 s passed unanswered
    assert other.voice.said[1][1] == 2.5


def test_voice_alone_asks_for_the_default_and_yes_can_be_its_confirm_word():
    u = user(target=0, screen=Screen(), imagines=False, confirm_word="yes")
    look(u, 0.0)
    assert look(u, 0.4) == "idle" and u.voice.said == [("yes", 0.4)]


def test_a_vocabulary_without_directions_drops_a_word_heard_as_one():
    heard = [VOCAB.command("left", t=1.0), VOCAB.command("go", t=1.0)]
    channel = SimpleNamespace(poll=lambda t: list(heard))
    events = EventLog(None)
    stage = VoiceStage(channel, events, outside=("nudge",))
    assert [c.word for c in stage.poll(1.0)] == ["go"]
    assert stage.outside_heard == 1 and events.count("voice_outside_vocabulary") == 1
    assert [c.word for c in VoiceStage(channel, events).poll(1.0)] == ["left", "go"]
