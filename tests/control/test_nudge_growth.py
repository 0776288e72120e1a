"""Voice step growth (control.nudge_growth): with halving, the step grows back towards K_h
from the third nudge in a row the same way; off (1) it only halves, as before."""
import numpy as np
import pytest

from brave_sim.control import HITLController, JointLimits
from tests.control.test_nudge_halving import IDLE, START, VOCAB, nudge

LIMITS = JointLimits.default()


def controller(**kw):
    return HITLController(0.0, 0.2, LIMITS, START, mode="base", nudge_halving=True, **kw)


def travels(ctl, words, dt=0.5):
    return [nudge(ctl, w, dt * k)[0] for k, w in enumerate(words)]


def test_growth_off_only_halves():
    words = ["right", "right", "left", "right", "right", "right", "right"]
    np.testing.assert_allclose(travels(controller(), words), [0.2, 0.2, -0.1, 0.05, 0.05, 0.05, 0.05])
    np.testing.assert_allclose(travels(controller(nudge_growth=1.0), words),
                               [0.2, 0.2, -0.1, 0.05, 0.05, 0.05, 0.05])


def test_third_nudge_the_same_way_doubles_the_step_up_to_kh():
    words = ["right", "right", "left", "right", "right", "right", "right", "right"]
    np.testing.assert_allclose(travels(controller(nudge_growth=2.0), words),
                               [0.2, 0.2, -0.1, 0.05, 0.05, 0.1, 0.2, 0.2])


def test_a_reversal_restarts_the_count():
    words = ["right", "left", "left", "right", "right", "left"]
    # 0.2, reversal 0.1, same way 0.1, reversal 0.05, same way 0.05 (second in a row), reversal
    np.testing.assert_allclose(travels(controller(nudge_growth=2.0), words),
                               [0.2, -0.1, -0.1, 0.05, 0.05, -0.025])


def test_bad_growth_is_refused():
    with pytest.raises(ValueError, match="nudge_growth"):
        controller(nudge_growth=0.5)


def nudges_to(ctl, target, tolerance=0.04, t0=0.0, words=60):
    """A voice-alone user at the controller level: nudges towards target until within
    tolerance, a word every 0.8 s; returns how many words it took."""
    for k in range(words):
        error = target - ctl.targets[0]
        if abs(error) <= tolerance:
            return k
        ctl.handle(VOCAB.command("right" if error > 0 else "left", t=t0 + 0.8 * k))
        ctl.step(IDLE)
    return words


def test_a_far_target_after_a_fine_one_is_reached_in_fewer_words():
    counts = {}
    for growth in (1.0, 2.0):
        ctl = controller(nudge_growth=growth, nudge_min=0.125)
        first = nudges_to(ctl, 0.09 + 0.0)  # a bisection: the step ends small
        assert abs(0.09 - ctl.targets[0]) <= 0.04 and first > 1
        counts[growth] = nudges_to(ctl, ctl.targets[0] + 0.6, t0=0.8 * first + 0.5)
    assert counts[2.0] < counts[1.0]
