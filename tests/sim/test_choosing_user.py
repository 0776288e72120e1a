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


# ------------------------------------------------------------ fine adjustment (a model)
def aiming(bearing, **settings):
    screen = Screen(phase="proposed", chosen=1)
    return ChoosingUser(1, screen, Voice(), UserSettings(reaction_delay_s=0.3, dwell_s=0.2, decoder_lag_s=0.2,
                                                         drive_speed_rad_s=0.15, tolerance_rad=0.03,
                                                         **settings), True, bearing=bearing), screen


def see(u, t, base, speed=0.0):
    u.observe(SimpleNamespace(t=t, positions=np.array([base] + [0.0] * 6),
                              velocities=np.array([speed] + [0.0] * 6)))
    return u.act(t)


def test_it_waits_for_the_base_to_rest_then_imagines_the_side_toward_its_cup_for_the_error_then_looks_again():
    u, _ = aiming(bearing=0.50)  # the hand will stand at 0.44: its cup is at the larger yaw, i.e. left
    assert see(u, 0.0, 0.2, speed=1.0) == "idle"
    assert see(u, 0.3, 0.44, speed=1.0) == "idle"
    assert see(u, 0.6, 0.44) == "idle"  # sees 0.3: still turning
    assert see(u, 0.9, 0.44) == "idle"  # sees 0.6: at rest, for dwell_s from now
    assert see(u, 1.1, 0.44) == "left"  # 0.06 rad off, to the left ...
    assert see(u, 1.4, 0.44) == "left"  # ... held 0.06 / 0.15 = 0.4 s
    assert see(u, 1.5, 0.46, speed=0.15) == "idle"  # the pulse is over: wait for its result
    assert see(u, 1.8, 0.49) == "idle" and u.voice.said == []  # off the cup: no confirm yet
    for t in (2.0, 2.1, 2.2, 2.3):  # sees 1.5 (moving) at 2.0, then at rest from 2.1 on
        assert see(u, t, 0.49) == "idle"
    assert u.voice.said == [("go", 2.3)]  # seen aligned (within tolerance) at rest: confirmed


def test_a_hand_beyond_its_cup_is_brought_back_by_the_right_side_and_reaching_keeps_adjusting():
    u, screen = aiming(bearing=0.30)
    for t in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5):
        intent = see(u, t, 0.40)
    assert intent == "right" and u.voice.said == []
    screen.display["phase"] = "reach"
    v, screen = aiming(bearing=-0.30)
    screen.display["phase"] = "reach"
    for t in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5):
        intent = see(v, t, -0.20)
    assert intent == "right"  # the cup at the smaller yaw: right


def test_without_a_bearing_it_confirms_at_once_as_before():
    screen = Screen(phase="proposed", chosen=1)
    u = ChoosingUser(1, screen, Voice(), UserSettings(reaction_delay_s=0.3), True)
    see(u, 0.0, 0.0)
    assert see(u, 0.4, 0.0) == "idle" and u.voice.said == [("go", 0.4)]
