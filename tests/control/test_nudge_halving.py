"""Voice step halving (control.nudge_halving): a reversal halves the joint's step, a floor
holds, a mode switch or a long pause restores K_h, and off it changes nothing."""
import numpy as np
import pytest

from brave_sim.control import HITLController, JointLimits
from brave_sim.interfaces import Decision
from brave_sim.voice.vocabulary import DEFAULT as VOCAB

LIMITS = JointLimits.default()
START = np.array([0.0, 0.5, 0.2, 0.2, 0.2, 0.2, 0.2])
IDLE = Decision(t=0.0, label="idle", action=0, confidence=0.9, probabilities={"idle": 0.9})


def nudge(ctl, word, t):
    """Say one nudge word at t and apply it at the next decision; returns the base's travel."""
    before = ctl.targets[0]
    event = ctl.handle(VOCAB.command(word, t=t))
    ctl.step(IDLE)
    return ctl.targets[0] - before, event


def controller(**kw):
    return HITLController(0.0, 0.2, LIMITS, START, mode="base", nudge_halving=True, **kw)


def test_reversal_halves_the_step_and_same_way_keeps_it():
    ctl = controller()
    travels = [nudge(ctl, w, t)[0] for t, w in enumerate(["right", "right", "left", "right", "right"])]
    np.testing.assert_allclose(travels, [0.2, 0.2, -0.1, 0.05, 0.05])


def test_step_floor_holds():
    ctl = controller(nudge_min=0.25)
    words = ["right", "left"] * 4
    travels = [abs(nudge(ctl, w, 0.5 * t)[0]) for t, w in enumerate(words)]
    assert min(travels) == pytest.approx(0.05)  # 0.25 x K_h, not 0.2 / 2**7
    np.testing.assert_allclose(travels[:3], [0.2, 0.1, 0.05])


def test_mode_switch_and_long_pause_restore_kh():
    ctl = controller(nudge_reset_s=3.0)
    nudge(ctl, "right", 0.0)
    assert abs(nudge(ctl, "left", 1.0)[0]) == pytest.approx(0.1)
    ctl.handle(VOCAB.command("elbow", t=1.5))
    ctl.handle(VOCAB.command("base", t=1.6))
    assert nudge(ctl, "right", 2.0)[0] == pytest.approx(0.2)  # a reversal, but a fresh start
    assert abs(nudge(ctl, "left", 2.5)[0]) == pytest.approx(0.1)
    assert nudge(ctl, "right", 10.0)[0] == pytest.approx(0.2)  # 7.5 s of silence: K_h again


def test_mode_switch_keeps_the_step_when_told_to():
    ctl = controller(nudge_reset_on_mode=False)
    nudge(ctl, "right", 0.0)
    nudge(ctl, "left", 1.0)
    ctl.handle(VOCAB.command("elbow", t=1.5))
    ctl.handle(VOCAB.command("base", t=1.6))
    assert nudge(ctl, "left", 2.0)[0] == pytest.approx(-0.1)


def test_nudge_event_and_log_carry_the_step():
    ctl = controller()
    _, first = nudge(ctl, "right", 0.0)
    _, second = nudge(ctl, "left", 1.0)
    assert first["step"] == pytest.approx(0.2) and second["step"] == pytest.approx(0.1)
    # the event's value is what the nudge adds to H (in K_h units): K_h * value = the travel
    assert 0.2 * second["value"] == pytest.approx(-0.1)
    assert [row[3] for row in ctl.nudge_log] == pytest.approx([0.2, 0.1])


def test_off_by_default_leaves_the_law_unchanged():
    words = ["right", "right", "left", "right", "left", "left"]
    plain = HITLController(0.02, 0.2, LIMITS, START, mode="base")
    off = HITLController(0.02, 0.2, LIMITS, START, mode="base", nudge_halving=False)
    for ctl in (plain, off):
        assert ctl.nudge_halving is False
    traces = []
    for ctl in (plain, off):
        trace = []
        for t, w in enumerate(words):
            event = ctl.handle(VOCAB.command(w, t=t))
            assert event["value"] == VOCAB.command(w).value  # the raw +1 / -1, as before
            trace.append(ctl.step(IDLE).copy())
        traces.append(np.array(trace))
    np.testing.assert_array_equal(traces[0], traces[1])
    # every nudge moved the base by exactly K_h: no halving when off
    np.testing.assert_allclose(np.abs(np.diff(traces[0][:, 0], prepend=0.0)), 0.2)


def test_bad_floor_is_refused():
    with pytest.raises(ValueError):
        controller(nudge_min=0.0)


def voice_alone(halving, target=0.09, tolerance=0.04, kh=0.2, words=40):
    """A voice-alone bisection user at the controller level: sees the target, says a nudge
    towards it while off by more than the tolerance. Returns the final error."""
    ctl = HITLController(0.0, kh, LIMITS, START, mode="base", nudge_halving=halving)
    for k in range(words):
        error = target - ctl.targets[0]
        if abs(error) <= tolerance:
            break
        ctl.handle(VOCAB.command("right" if error > 0 else "left", t=1.0 * k))
        ctl.step(IDLE)
    return abs(target - ctl.targets[0])


def test_halving_converges_where_a_fixed_large_step_hops():
    assert voice_alone(halving=False) > 0.04  # 0.09 -> -0.11 -> 0.09 ... for ever
    assert voice_alone(halving=True) <= 0.04
