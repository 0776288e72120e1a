"""user.nudge_after_landing: the simulated user (a model), nudging by voice alone, says its next
fine nudge only once its last one could be seen landed (word end + expected recognition delay +
the servo's step time + reaction), not as soon as the word could have been heard."""
import numpy as np

from brave_sim.sim.user import NUDGE_SETTLE_S, Observation, SimulatedUser, UserSettings

PLAN = {"base": 0.5, "elbow_reach": 0.8, "fingers_closed": [1.0] * 5, "elbow_lift": 0.5}
WORD_S, LATENCY_S = 0.5, 0.4


class _Voice:
    def __init__(self):
        self.said: list[tuple[str, float]] = []

    def say(self, word, t):
        self.said.append((word, t))
        return t + WORD_S


def _words(nudge_after_landing: bool, base: float = 0.45, **more) -> list[tuple[str, float]]:
    """What the voice-alone user says in 3 s while it sees the base stay at `base` (0.05 short of
    the target: inside the nudge zone, outside tolerance; the nudge has not moved it yet)."""
    settings = UserSettings(reaction_delay_s=0.0, perception_noise_rad=0.0, tolerance_rad=0.03,
                            nudge_step_rad=0.1, drive_speed_rad_s=0.0, word_gap_s=0.3,
                            expect_latency_s=LATENCY_S, patience_s=0.0,
                            nudge_after_landing=nudge_after_landing, **more)
    voice = _Voice()
    user = SimulatedUser(PLAN, voice, settings)
    for t in np.arange(0.0, 3.0, 0.05):
        user.observe(Observation(float(t), np.array([base, 0.5, 0, 0, 0, 0, 0], float), "base", False))
        user.act(float(t))
    return voice.said


def test_default_user_repeats_the_nudge_once_it_could_have_been_heard():
    said = _words(False)
    assert [w for w, _ in said[:2]] == ["up", "up"]
    assert said[1][1] < WORD_S + LATENCY_S + NUDGE_SETTLE_S


def test_careful_user_waits_to_see_its_nudge_land_before_the_next():
    said = _words(True)
    assert [w for w, _ in said[:2]] == ["up", "up"]  # an unheard word is still repeated
    assert said[1][1] >= WORD_S + LATENCY_S + NUDGE_SETTLE_S
    gaps = np.diff([t for _, t in said])
    assert np.all(gaps >= WORD_S + LATENCY_S + NUDGE_SETTLE_S - 1e-9)
    assert len(said) < len(_words(False))


def test_coarse_pipelined_nudges_far_from_the_target_are_unchanged():
    # far from the target (0.5 rad, outside the nudge zone) coarse travel pipelines nudges the
    # same way before the last is seen; the wait is for fine nudges only
    coarse = dict(coarse_by_voice=True, pipeline_nudges=True, coarse_fraction=0.5)
    careful, default = _words(True, base=0.0, **coarse), _words(False, base=0.0, **coarse)
    assert careful == default
    assert careful[1][1] < WORD_S + LATENCY_S + NUDGE_SETTLE_S  # said before the first landed


def test_option_alone_leaves_the_acceptance_as_it_was():
    # the next nudge waits, the judgement "placed" does not (that is accept_after_landing's job)
    from tests.sim.test_accept_after_landing import accepted_at

    assert accepted_at(nudge_after_landing=True) == accepted_at()
    assert accepted_at(nudge_after_landing=True, accept_after_landing=True) >= 0.5 + 0.4 + NUDGE_SETTLE_S
