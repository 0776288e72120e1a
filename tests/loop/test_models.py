"""The simulated decoder, voice channel and user: models, checked against their own spec."""
import numpy as np
import pytest

from brave_sim.sim.decoder_model import SimulatedDecoder, default_confusion
from brave_sim.sim.user import Observation, SimulatedUser, UserSettings
from brave_sim.sim.voice_model import SimulatedVoiceChannel

PLAN = {"base": 0.5, "elbow_reach": 1.0, "elbow_lift": 0.6, "fingers_closed": np.full(5, 1.0)}


def test_perfect_decoder_returns_the_intent_after_its_latency():
    dec = SimulatedDecoder(np.eye(3), latency_s=0.2, rng=np.random.default_rng(0))
    dec.observe_intent("left", 1.0)
    assert dec.decide(1.1).label == "idle"
    d = dec.decide(1.25)
    assert d.label == "left" and d.action == -1
    assert sum(d.probabilities.values()) == pytest.approx(1.0)
    assert max(d.probabilities, key=d.probabilities.get) == "left"


def test_decoder_draws_through_its_confusion_matrix():
    confusion = np.array([[0.6, 0.3, 0.1], [0.1, 0.8, 0.1], [0.2, 0.2, 0.6]])
    dec = SimulatedDecoder(confusion, latency_s=0.0, rng=np.random.default_rng(1))
    dec.observe_intent("left", 0.0)
    labels = [dec.decide(0.1 + i * 0.01).label for i in range(4000)]
    freq = [labels.count(c) / len(labels) for c in ("left", "right", "idle")]
    np.testing.assert_allclose(freq, confusion[0], atol=0.03)
    np.testing.assert_allclose(default_confusion(0.8).sum(axis=1), 1.0)


def test_voice_model_hears_after_word_and_latency():
    voice = SimulatedVoiceChannel(accuracy=1.0, rejection_rate=0.0, latency_s=0.3, word_s=0.5)
    done = voice.say("elbow", 1.0)
    assert done == pytest.approx(1.5)
    assert voice.poll(1.7) == []
    (cmd,) = voice.poll(1.8)
    assert (cmd.kind, cmd.value, cmd.word) == ("mode", "elbow", "elbow")


def test_voice_model_drops_and_mishears_at_its_rates():
    voice = SimulatedVoiceChannel(accuracy=0.0, rejection_rate=1.0, rng=np.random.default_rng(0))
    for i in range(20):
        voice.say("grip", i)
    assert voice.poll(100.0) == [] and voice.dropped == 20
    voice = SimulatedVoiceChannel(accuracy=0.0, rejection_rate=0.0, rng=np.random.default_rng(0))
    for i in range(20):
        voice.say("grip", i)
    heard = voice.poll(100.0)
    assert len(heard) == 20 and all(c.word != "grip" for c in heard)


class Ear:
    """Collects what the user says (the words, not a recogniser)."""

    def __init__(self):
        self.words = []

    def say(self, word, t):
        self.words.append((word, t))
        return t + 0.5


def user_at(positions, mode="base", stopped=False, decoded="idle", **settings):
    ear = Ear()
    user = SimulatedUser(PLAN, ear, UserSettings(reaction_delay_s=0.2, perception_noise_rad=0.0,
                                                 **settings), np.random.default_rng(0))
    obs = Observation(0.0, np.asarray(positions, float), mode, stopped, False, decoded)
    user.observe(obs)
    return user, ear


def test_user_waits_its_reaction_delay_then_intends_toward_the_target():
    user, _ = user_at(np.zeros(7))
    assert user.act(0.1) == "idle"          # has not seen anything yet
    assert user.act(0.25) == "right"        # base must go from 0 to +0.5


def test_user_switches_mode_by_saying_the_word():
    user, ear = user_at(np.zeros(7), mode="fingers")
    assert user.act(0.3) == "idle"
    assert ear.words == [("base", 0.3)]


def test_user_nudges_near_the_target_and_moves_on_when_there():
    user, ear = user_at([0.45, 0, 0, 0, 0, 0, 0])
    assert user.act(0.3) == "idle" and ear.words == [("up", 0.3)]
    # the nudge landed: the base now sits within tolerance; after a short dwell, next phase
    for step in range(30):
        t = 0.5 + step * 0.1
        user.observe(Observation(t, np.array([0.49, 0, 0, 0, 0, 0, 0.0]), "base", False))
        user.act(t)
    assert user.phase == "reach"
    assert ear.words[-1][0] == "elbow"  # and asks for the elbow


def test_user_plans_a_movement_and_lets_go_before_the_target():
    user, _ = user_at(np.zeros(7), drive_speed_rad_s=0.5)
    assert user.act(0.25) == "right"
    intents = []
    for step in range(1, 21):  # the arm never moves: the planned intent is held regardless
        t = 0.25 + step * 0.07
        user.observe(Observation(t - 0.2, np.zeros(7), "base", False))
        intents.append(user.act(t))
    # held for (0.5 - 0.015) / 0.5 = 0.97 s, then let go to see where the arm went
    assert intents[:13] == ["right"] * 13 and intents[14:] == ["idle"] * 6


def test_user_says_go_after_an_unwanted_stop():
    user, ear = user_at(np.zeros(7), stopped=True)
    user.act(0.3)
    assert ear.words == [("go", 0.3)]


def test_user_rejects_a_decoder_that_keeps_going_the_wrong_way():
    ear = Ear()
    user = SimulatedUser(PLAN, ear, UserSettings(reaction_delay_s=0.0, perception_noise_rad=0.0),
                         np.random.default_rng(0))
    for i in range(10):
        t = i * 0.07
        user.observe(Observation(t, np.zeros(7), "base", False, False, "left"))
        user.act(t)
    assert ("no" in [w for w, _ in ear.words])


def _feed(user, decoded_at, t_end, dt=1 / 15, delay=0.35):
    """Show the user the arm at rest and the decoded label decoded_at(t) every dt until t_end."""
    t = 0.0
    while t < t_end:
        user.observe(Observation(t, np.zeros(7), "base", False, False, decoded_at(t)))
        user.act(t)
        t += dt


def test_user_rejects_a_wrong_action_after_its_reaction_delay_not_after_four_of_eight():
    ear = Ear()
    user = SimulatedUser(PLAN, ear, UserSettings(reaction_delay_s=0.35, perception_noise_rad=0.0,
                                                 reject_after=3, reject_memory=4),
                         np.random.default_rng(0))
    # the user wants "right" (the base target is +0.5 rad); the decoder goes left from 1.0 s
    _feed(user, lambda t: "left" if t >= 1.0 else "idle", 2.5)
    (word, t_said), = [(w, t) for w, t in ear.words if w == "no"]
    # the third wrong decision (about 1.2 s) seen 0.35 s later, at the next 15 Hz tick
    assert 1.45 <= t_said <= 1.65


def test_user_does_not_reject_a_single_stray_step_or_a_lagging_stop():
    ear = Ear()
    user = SimulatedUser(PLAN, ear, UserSettings(reaction_delay_s=0.35, perception_noise_rad=0.0,
                                                 decoder_lag_s=0.3), np.random.default_rng(0))
    # one stray "left" at 1.0 s, then the decoder follows the intent ("right") from 1.2 s
    _feed(user, lambda t: "left" if 1.0 <= t < 1.05 else ("right" if t >= 1.2 else "idle"), 3.0)
    assert "no" not in [w for w, _ in ear.words]


def test_user_holds_imagery_at_least_min_imagery_s():
    user, _ = user_at(np.zeros(7), drive_speed_rad_s=0.5, min_imagery_s=2.0)
    assert user.act(0.25) == "right"
    intents = []
    for step in range(1, 41):
        t = 0.25 + step * 0.07
        user.observe(Observation(t - 0.2, np.zeros(7), "base", False))
        intents.append(user.act(t))
    held = next(i for i, v in enumerate(intents) if v != "right")
    assert held == 28  # 2.0 s / 0.07 s: longer than the 0.97 s of travel it planned


# ---------------------------------------------------------------- the trained user
class Channel(Ear):
    """An ear that reports when the word ends (0.5 s), as a voice channel does."""

    def say(self, word, t):
        super().say(word, t)
        return t + 0.5


def _run_user(settings, positions_of, mode_of, until=6.0, dt=1 / 15, phase=0):
    ear = Channel()
    user = SimulatedUser(PLAN, ear, settings, rng=np.random.default_rng(0))
    user.phase_index = phase
    intents = []
    for k in range(int(until / dt)):
        t = k * dt
        user.observe(Observation(t, positions_of(t), mode_of(t), False))
        intents.append(user.act(t))
    return user, ear, intents


def test_trained_user_calls_grip_in_the_active_mode_without_switching():
    at_reach = np.array([0.5, 1.0, 0, 0, 0, 0, 0])
    settings = UserSettings(use_poses=True, pose_without_mode=True, perception_noise_rad=0.0)
    user, ear, _ = _run_user(settings, lambda t: at_reach, lambda t: "elbow", phase=1)
    words = [w for w, _ in ear.words]
    assert "grip" in words and "fingers" not in words and "hand" not in words


def test_coarse_travel_by_voice_one_nudge_at_a_time_with_the_chosen_words():
    far = np.array([0.0, 0, 0, 0, 0, 0, 0])  # base target 0.5, K_h 0.2: voice
    settings = UserSettings(coarse_by_voice=True, nudge_step_rad=0.2, nudge_plus="right",
                            nudge_minus="left", drive_speed_rad_s=0.3, perception_noise_rad=0.0)
    user, ear, intents = _run_user(settings, lambda t: far, lambda t: "base", until=4.0)
    words = [w for w, _ in ear.words]
    assert words and set(words) == {"right"}
    # one at a time: the next nudge only once the last could have been seen landing
    gaps = np.diff([t for _, t in ear.words])
    assert np.all(gaps >= 0.5 + settings.expect_latency_s)
    assert set(intents) == {"idle"}  # imagery rests while the voice does the coarse travel


def test_with_ka_zero_the_user_does_not_imagine():
    near = np.array([0.45, 0, 0, 0, 0, 0, 0])  # 0.05 rad short of the base target
    settings = UserSettings(drive_speed_rad_s=0.0, perception_noise_rad=0.0, nudge_plus="right")
    _, ear, intents = _run_user(settings, lambda t: near, lambda t: "base", until=3.0)
    assert set(intents) == {"idle"} and ear.words and ear.words[0][0] == "right"


def test_user_goes_back_after_a_switch_when_an_earlier_joint_drifted():
    drifted = np.array([0.3, 0.0, 0, 0, 0, 0, 0])  # base 0.2 rad off its target
    settings = UserSettings(recheck_on_switch=True, perception_noise_rad=0.0)
    ear = Channel()
    user = SimulatedUser(PLAN, ear, settings, rng=np.random.default_rng(0))
    user.phase_index = 1  # reaching, just switched to the elbow
    for k in range(20):
        user.observe(Observation(k / 15, drifted, "elbow", False))
        user.act(k / 15)
    assert user.phase == "turn" and ("base", ) == tuple(w for w, _ in ear.words[:1])
