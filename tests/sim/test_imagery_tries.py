"""user.imagery_tries: the simulated user (a model) with fine travel by imagery gives imagery up
for a target after that many bursts that did not bring the joint closer, and nudges by voice."""
import numpy as np

from brave_sim.sim.user import Observation, SimulatedUser, UserSettings

PLAN = {"base": 0.5, "elbow_reach": 0.8, "fingers_closed": [1.0] * 5, "elbow_lift": 0.5}


class _Voice:
    def __init__(self):
        self.said: list[tuple[str, float]] = []

    def say(self, word, t):
        self.said.append((word, t))
        return t + 0.5


def _run(tries: int, moves: bool, seconds: float = 12.0):
    """The base 0.08 short of its target (inside the nudge zone); the decoder moves it at
    0.05 rad/s while the user imagines (`moves`), or never."""
    settings = UserSettings(reaction_delay_s=0.0, perception_noise_rad=0.0, tolerance_rad=0.03,
                            nudge_step_rad=0.1, drive_speed_rad_s=0.15, min_imagery_s=2.0,
                            decoder_lag_s=0.0, fine_by_imagery=True, imagery_tries=tries)
    voice = _Voice()
    user = SimulatedUser(PLAN, voice, settings)
    base, intents = 0.42, []
    for t in np.arange(0.0, seconds, 0.05):
        user.observe(Observation(float(t), np.array([base, 0.5, 0, 0, 0, 0, 0], float), "base", False))
        intents.append(user.act(float(t)))
        if moves and user.intent == "right":
            base = min(base + 0.05 * 0.05, 0.55)
    return voice.said, intents, user


def test_imagery_that_moves_nothing_is_given_up_for_a_nudge():
    said, intents, user = _run(tries=1, moves=False)
    assert "right" in intents[:5]  # the first try is imagery
    assert [w for w, _ in said][:1] == ["up"]  # then the voice
    assert any(e["event"] == "user_imagery_given_up" and e["target"] == "base" for e in user.events)
    t_word = said[0][1]
    assert t_word >= 2.0  # only after the whole burst


def test_default_user_keeps_imagining():
    said, intents, _ = _run(tries=0, moves=False)
    assert said == []
    assert intents.count("right") > 0.5 * len(intents)


def test_imagery_that_works_is_kept():
    said, intents, user = _run(tries=1, moves=True)
    assert not any(w in ("up", "down") for w, _ in said)  # no nudge: imagery placed the base
    assert user.phase != "turn"
    assert not any(e["event"] == "user_imagery_given_up" for e in user.events)


def test_bursts_cut_short_at_the_tolerance_edge_count_too():
    """The base sits just outside the tolerance: perception noise makes the user start a burst, see
    the base within tolerance a moment later, and start again, never finishing one. Their time
    adds up, and the user turns to a nudge once it reaches the tries' worth."""
    settings = UserSettings(reaction_delay_s=0.0, perception_noise_rad=0.01, tolerance_rad=0.03,
                            nudge_step_rad=0.1, drive_speed_rad_s=0.15, min_imagery_s=2.0,
                            decoder_lag_s=0.0, fine_by_imagery=True, imagery_tries=1,
                            dwell_s=0.5)
    voice = _Voice()
    user = SimulatedUser(PLAN, voice, settings, rng=np.random.default_rng(4))
    starts = 0
    for t in np.arange(0.0, 20.0, 0.05):
        user.observe(Observation(float(t), np.array([0.465, 0.5, 0, 0, 0, 0, 0], float), "base", False))
        before = user.intent
        user.act(float(t))
        starts += before != "right" and user.intent == "right"
    given_up = [e for e in user.events if e["event"] == "user_imagery_given_up"]
    assert starts > 3 and given_up
    assert voice.said and voice.said[0][0] == "up" and voice.said[0][1] >= given_up[0]["t"]
