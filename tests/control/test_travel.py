"""Who moved the arm: the controller's applied-travel ledger on tiny scripted episodes."""
import math

import numpy as np
import pytest

from brave_sim.control import HITLController, JointLimits, pose_angles
from brave_sim.interfaces import Command, Decision

LIMITS = JointLimits.default()
START = np.array([0.0, 0.5, 0.2, 0.2, 0.2, 0.2, 0.2])


def decision(label, t):
    return Decision(t=t, label=label, action={"left": -1, "right": 1, "idle": 0}[label],
                    confidence=0.9, probabilities={label: 0.9})


def nudge(value, t):
    return Command("nudge", value, "right" if value > 0 else "left", 0.9, t=t)


def test_only_voice_moves_the_arm_share_zero():
    ctl = HITLController(0.05, 0.1, LIMITS, START)  # base mode
    for k in range(3):
        ctl.handle(nudge(+1, t=k * 0.2))
        ctl.step(decision("idle", t=k * 0.2 + 0.1))
    travel = ctl.travel.as_dict()
    assert travel["voice_rad"] == pytest.approx(0.3)
    assert travel["decoder_rad"] == 0.0 and travel["pose_rad"] == 0.0
    assert ctl.travel.decoder_share == 0.0


def test_only_the_decoder_moves_the_arm_share_one():
    ctl = HITLController(0.05, 0.1, LIMITS, START)
    for k in range(4):
        ctl.step(decision("right", t=k * 0.1))
    assert ctl.travel.decoder_rad == pytest.approx(0.2)
    assert ctl.travel.decoder_share == 1.0


def test_nothing_moved_has_no_share():
    ctl = HITLController(0.05, 0.1, LIMITS, START)
    ctl.step(decision("idle", t=0.0))
    assert math.isnan(ctl.travel.decoder_share)


def test_a_step_into_the_joint_limit_counts_what_was_applied():
    start = START.copy()
    start[0] = LIMITS.upper[0] - 0.02
    ctl = HITLController(0.05, 0.1, LIMITS, start)
    for k in range(3):
        ctl.step(decision("right", t=k * 0.1))
    assert ctl.travel.decoder_rad == pytest.approx(0.02)


def test_decoder_and_voice_in_one_step_each_count_in_full():
    ctl = HITLController(0.05, 0.1, LIMITS, START)
    ctl.handle(nudge(-1, t=0.0))
    ctl.step(decision("right", t=0.1))       # +0.05 by the decoder, -0.1 by the voice
    assert ctl.targets[0] == pytest.approx(-0.05)
    assert ctl.travel.decoder_rad == pytest.approx(0.05)
    assert ctl.travel.voice_rad == pytest.approx(0.1)
    assert ctl.travel.decoder_share == pytest.approx(1 / 3)


def test_a_rejected_action_counts_nothing_for_the_decoder():
    ctl = HITLController(0.05, 0.1, LIMITS, START, reaction_s=0.0, word_s=0.0)
    for k in range(3):
        ctl.step(decision("right", t=k * 0.1))
    ctl.handle(Command("reject", None, "no", 0.9, t=0.5))
    assert ctl.targets[0] == pytest.approx(0.0)
    assert ctl.travel.decoder_rad == pytest.approx(0.0, abs=1e-12)
    assert ctl.travel.decoder_cancelled_rad == pytest.approx(0.15)


def test_a_pose_counts_the_finger_travel_it_set():
    ctl = HITLController(0.05, 0.1, LIMITS, START)
    ctl.handle(Command("pose", "grip", "grip", 0.9, t=0.0))
    expected = float(np.sum(np.abs(pose_angles("grip", LIMITS) - START[2:])))
    assert ctl.travel.pose_rad == pytest.approx(expected)
    assert ctl.travel.decoder_share == 0.0
