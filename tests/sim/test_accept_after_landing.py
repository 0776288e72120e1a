"""user.accept_after_landing: the simulated user (a model) judges a joint placed only once its
own last nudge could be seen landed, not on a position seen while the step was on its way."""
import numpy as np

from brave_sim.sim.user import NUDGE_SETTLE_S, Observation, SimulatedUser, UserSettings

PLAN = {"base": 0.5, "elbow_reach": 0.8, "fingers_closed": [1.0] * 5, "elbow_lift": 0.5}


class _Voice:
    def say(self, word, t):
        return t + 0.5  # every word takes 0.5 s


def accepted_at(accept_after_landing: bool = False, **more) -> float | None:
    """When the user declares the turn done, seeing the base within tolerance all along after
    it said a nudge at t = 0 (as when the arm passes through the target mid-step); `more`:
    further UserSettings."""
    settings = UserSettings(reaction_delay_s=0.0, perception_noise_rad=0.0, tolerance_rad=0.04,
                            nudge_step_rad=0.1, accept_after_landing=accept_after_landing, **more)
    user = SimulatedUser(PLAN, _Voice(), settings)
    user.observe(Observation(0.0, np.array([0.3, 0.5, 0, 0, 0, 0, 0], float), "base", False))
    user.act(0.0)
    assert user._say(settings.nudge_plus, 0.0)
    for t in np.arange(0.05, 3.0, 0.05):
        user.observe(Observation(t, np.array([0.49, 0.5, 0, 0, 0, 0, 0], float), "base", False))
        user.act(t)
        if user.phase != "turn":
            return float(t)
    return None


def test_default_user_accepts_once_the_word_should_have_been_heard():
    t = accepted_at(False)
    assert t is not None and t < 0.5 + 0.4 + NUDGE_SETTLE_S


def test_careful_user_waits_until_its_nudge_could_be_seen_landed():
    t = accepted_at(True)
    assert t is not None and t >= 0.5 + 0.4 + NUDGE_SETTLE_S
