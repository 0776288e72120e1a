"""control.nudge_reset_on_pose: with halving, a pose word restores K_h for every joint (the lift
after the grip is a new sub-task); off, a pose leaves the halved step as it was."""
import numpy as np
import pytest

from brave_sim.control import HITLController, JointLimits
from tests.control.test_nudge_halving import START, VOCAB, nudge

LIMITS = JointLimits.default()


def halved_then_pose(**kw) -> HITLController:
    """Base step halved twice (0.2 -> 0.05), then "grip" within the 3 s reset pause."""
    ctl = HITLController(0.0, 0.2, LIMITS, START, mode="base", nudge_halving=True, **kw)
    travels = [nudge(ctl, w, 0.5 * k)[0] for k, w in enumerate(["right", "left", "right"])]
    np.testing.assert_allclose(travels, [0.2, -0.1, 0.05])
    event = ctl.handle(VOCAB.command("grip", t=1.6))
    assert event["event"] == "pose"
    return ctl


def test_pose_keeps_the_halved_step_by_default():
    ctl = halved_then_pose()
    assert nudge(ctl, "right", 2.0)[0] == pytest.approx(0.05)


def test_pose_restores_kh_when_told_to():
    ctl = halved_then_pose(nudge_reset_on_pose=True)
    assert ctl.nudge_step(0) == pytest.approx(0.2)
    assert nudge(ctl, "right", 2.0)[0] == pytest.approx(0.2)
    # and it is a fresh bisection: the next reversal halves from K_h, not from the old step
    assert nudge(ctl, "left", 2.5)[0] == pytest.approx(-0.1)


def test_pose_reset_restores_every_joint_also_the_inactive_ones():
    ctl = HITLController(0.0, 0.2, LIMITS, START, mode="elbow", nudge_halving=True,
                         nudge_reset_on_pose=True)
    for k, w in enumerate(["up", "down", "up"]):
        ctl.handle(VOCAB.command(w, t=0.5 * k))
    assert ctl.nudge_step(1) == pytest.approx(0.05)
    ctl.handle(VOCAB.command("open", t=1.6))
    assert ctl.nudge_step(1) == pytest.approx(0.2)


def test_pose_reset_without_halving_changes_nothing():
    ctl = HITLController(0.0, 0.2, LIMITS, START, mode="base", nudge_reset_on_pose=True)
    travels = [nudge(ctl, w, 0.5 * k)[0] for k, w in enumerate(["right", "left", "right"])]
    ctl.handle(VOCAB.command("grip", t=1.6))
    travels.append(nudge(ctl, "left", 2.0)[0])
    np.testing.assert_allclose(travels, [0.2, -0.2, 0.2, -0.2])
