"""Control designs (brave_sim/control/designs.py) on scripted decisions and words."""
import numpy as np
import pytest

from brave_sim.control import HITLController, JointLimits
from brave_sim.control.designs import Discrete, Velocity, VoiceGated, lr_margin, make_design
from brave_sim.errors import BraveError
from brave_sim.interfaces import Decision
from brave_sim.config import VoiceGatedControl
from brave_sim.voice.vocabulary import DEFAULT as VOCAB

LIMITS = JointLimits.default()


def dec(left, right, idle, t=0.0):
    probs = {"left": left, "right": right, "idle": idle}
    label = max(probs, key=probs.get)
    return Decision(t, label, {"left": -1, "right": 1, "idle": 0}[label], probs[label], probs)


def say(word, t=0.0):
    return VOCAB.command(word, t=t)


def test_discrete_passes_the_decision_through_unchanged():
    d = dec(0.2, 0.1, 0.7)
    assert Discrete().shape(d, 0.0) is d


def test_gate_closed_gives_the_discrete_decision_and_a_mode_word_opens_it():
    gate = VoiceGated(margin=0.2, at_start=False)
    d = dec(0.1, 0.3, 0.6)  # 3-class: idle
    assert gate.shape(d, 0.0) is d
    gate.hear(say("elbow", 1.0), 1.0)
    assert gate.is_open
    out = gate.shape(d, 1.1)  # left vs right only: right wins 0.3 : 0.1
    assert (out.label, out.action) == ("right", 1)
    assert out.probabilities == d.probabilities


def test_gated_decisions_are_only_left_or_right_beyond_the_margin():
    gate = VoiceGated(margin=0.3)  # open from the start
    assert gate.shape(dec(0.3, 0.1, 0.6), 0.0).action == -1  # margin 0.5
    assert gate.shape(dec(0.12, 0.1, 0.78), 0.0).label == "idle"  # margin 0.09 < 0.3
    assert gate.shape(dec(0.2, 0.2, 0.6), 0.0).action == 0  # balanced
    labels = {gate.shape(dec(*p), 0.0).label for p in np.random.default_rng(0).dirichlet([1, 1, 1], 200)}
    assert labels <= {"left", "right", "idle"} and "left" in labels and "right" in labels
    assert lr_margin({"left": 0.0, "right": 0.0, "idle": 1.0}) == 0.0


@pytest.mark.parametrize("word", ["stop", "grip"])
def test_stop_or_a_pose_closes_the_gate(word):
    gate = VoiceGated(margin=0.1)
    gate.hear(say(word, 2.0), 2.0)
    assert not gate.is_open
    d = dec(0.1, 0.4, 0.5)
    assert gate.shape(d, 2.1) is d  # back to the 3-class decision
    gate.hear(say("go", 3.0), 3.0)
    assert gate.is_open and gate.shape(d, 3.1).label == "right"


def test_the_gate_times_out():
    gate = VoiceGated(margin=0.1, timeout_s=5.0)
    d = dec(0.1, 0.4, 0.5)
    assert gate.shape(d, 4.9).label == "right"
    assert gate.shape(d, 5.0) is d
    assert gate.summary()["gate_closed_by"] == {"timeout": 1}
    gate.hear(say("base", 6.0), 6.0)  # a mode word naming the active mode opens it too
    assert gate.shape(d, 10.9).label == "right" and gate.shape(d, 11.0) is d


def test_velocity_dead_band_gives_no_motion_for_balanced_probabilities():
    v = Velocity(gain=2.0, dead_band=0.1)
    for p in ([0.3, 0.3, 0.4], [0.45, 0.5, 0.05], [0.0, 0.0, 1.0]):
        out = v.shape(dec(*p), 0.0)
        assert out.action == 0.0 and out.label == "idle"


def test_velocity_sign_follows_p_right_minus_p_left_and_is_clipped():
    v = Velocity(gain=2.0, dead_band=0.1)
    assert v.shape(dec(0.1, 0.4, 0.5), 0.0).action == pytest.approx(0.4)  # 2 * (0.3 - 0.1)
    out = v.shape(dec(0.5, 0.2, 0.3), 0.0)
    assert out.action == pytest.approx(-0.4) and out.label == "left"
    assert v.shape(dec(0.0, 1.0, 0.0), 0.0).action == 1.0


def test_velocity_leak_accumulates_evidence():
    v = Velocity(gain=1.0, dead_band=0.2, leak=0.8)
    # each decision alone would move (0.3 > 0.2); accumulated, the first few stay in the band
    actions = [v.shape(dec(0.1, 0.4, 0.5), t).action for t in range(10)]
    assert actions[0] == 0.0 and actions[-1] > 0.0
    assert all(b >= a for a, b in zip(actions, actions[1:]))


def test_a_continuous_action_moves_the_controller_by_ka_times_it():
    ctl = HITLController(0.02, 0.05, LIMITS, np.zeros(7), mode="base")
    out = Velocity(gain=2.0, dead_band=0.1).shape(dec(0.1, 0.4, 0.5), 0.0)
    targets = ctl.step(out)
    assert targets[0] == pytest.approx(0.02 * 0.4)
    assert ctl.travel.decoder_rad == pytest.approx(0.008)


def test_voice_gated_without_a_margin_anywhere_is_one_sentence():
    with pytest.raises(BraveError, match="gate_margin"):
        make_design(VoiceGatedControl(), decoder=object())
    cfg = VoiceGatedControl(gate_margin=0.25)
    assert make_design(cfg, decoder=object()).margin == 0.25

    class Bundle:  # a calibration trade-off: steps at rest per margin, at two leaks
        manifest = {"gate": {"tradeoff": [
            {"leak": 0.0, "margin": m, "rest_moves": r} for m, r in ((0.1, 0.5), (0.2, 0.2), (0.3, 0.08))
        ] + [{"leak": 0.85, "margin": m, "rest_moves": r} for m, r in ((0.1, 0.3), (0.2, 0.04))]}}
    assert make_design(VoiceGatedControl(), Bundle()).margin == 0.3  # budget 0.1
    cfg = VoiceGatedControl(gate_rest_budget=0.3, evidence_leak=0.85)
    assert make_design(cfg, Bundle()).margin == 0.1
    with pytest.raises(BraveError, match="evidence_leak"):
        make_design(VoiceGatedControl(evidence_leak=0.5), Bundle())


def test_the_gate_accumulates_evidence_and_restarts_it_when_it_opens():
    gate = VoiceGated(margin=0.3, leak=0.5)
    d = dec(0.1, 0.3, 0.6)  # m = 0.5 each decision
    assert gate.shape(d, 0.0).label == "idle"  # e = 0.25
    assert gate.shape(d, 0.1).label == "right"  # e = 0.375
    gate.hear(say("elbow", 0.2), 0.2)
    assert gate.shape(d, 0.3).label == "idle"  # restarted
