"""Goal selection (brave_sim/control/goal_selection.py) on scripted decisions and words."""
import math

import numpy as np
import pytest

from brave_sim.control.designs import make_design
from brave_sim.control.goal_selection import GoalSelect, selection_rule_of, split
from brave_sim.decode.selection import evidence_step
from brave_sim.config import GoalSelectControl
from brave_sim.errors import BraveError
from brave_sim.interfaces import Decision
from brave_sim.voice.vocabulary import DEFAULT as VOCAB


def dec(left, right, t=0.0):
    probs = {"left": left, "right": right, "idle": max(0.0, 1 - left - right)}
    return Decision(t, "idle", 0, 0.5, probs)


def say(word, t=0.0):
    return VOCAB.command(word, t=t)


def plan(base):
    return {"base": base, "elbow_reach": -0.5, "elbow_lift": 0.2, "elbow_home": 0.0,
            "fingers_closed": [1.0] * 5, "fingers_open": [0.0] * 5}


def targets(p, stage):
    elbow = {"aim": p["elbow_home"], "reach": p["elbow_reach"], "close": p["elbow_reach"], "lift": p["elbow_lift"]}[stage]
    fingers = p["fingers_closed"] if stage in ("close", "lift") else p["fingers_open"]
    return np.array([p["base"], elbow] + fingers)


def design(n=2, threshold=3.0, **kw):
    plans = [plan(b) for b in np.linspace(-0.8, 0.8, n)]  # yaw order: candidate 0 is the rightmost
    return GoalSelect(plans, targets, np.zeros(7), threshold, clip=2.0, dead_s=0.0, **kw)


def test_split_keeps_the_larger_yaws_on_the_left():
    assert split((0, 1)) == ((1,), (0,))
    assert split((0, 1, 2, 3)) == ((2, 3), (0, 1))
    assert split((0, 1, 2)) == ((2,), (0, 1))


def test_evidence_is_the_clipped_log_ratio():
    assert evidence_step(0.5, 0.5, 2.0) == pytest.approx(0.0)
    assert evidence_step(0.6, 0.2, 2.0) == pytest.approx(math.log(3), rel=1e-4)
    assert evidence_step(0.99, 0.0, 2.0) == 2.0 and evidence_step(0.0, 0.99, 2.0) == -2.0


def test_evidence_accumulates_to_the_threshold_then_proposes_and_the_law_gets_no_action():
    d = design()
    out = d.shape(dec(0.6, 0.2, 0.0), 0.0)  # +1.1
    assert out.action == 0 and d.phase == "selecting"
    d.shape(dec(0.6, 0.2, 0.1), 0.1)  # +2.2
    assert d.phase == "selecting"
    d.shape(dec(0.6, 0.2, 0.2), 0.2)  # +3.3 >= 3: left, i.e. candidate 1
    assert (d.phase, d.chosen) == ("proposed", 1)
    assert d.targets[0] == pytest.approx(0.8) and d.targets[1] == 0.0  # turned to it, hand high
    assert d.proposals == [[0.0, 0.2, 1, "brain", None]]


def test_four_candidates_take_two_choices():
    d = design(n=4, threshold=1.5)
    d.shape(dec(0.1, 0.8), 0.0)  # right: candidates 0, 1
    assert d.in_play == (0, 1) and d.phase == "selecting" and d.evidence == 0.0
    d.shape(dec(0.8, 0.1), 0.1)  # left of those: 1
    assert (d.phase, d.chosen) == ("proposed", 1)
    assert [c[3] for c in d.choices] == ["right", "left"]


def test_go_confirms_and_the_autonomy_reaches_closes_and_lifts_when_the_command_arrives():
    d = design(threshold=1.0)
    d.shape(dec(0.1, 0.8), 0.0)
    assert d.chosen == 0
    d.hear(say("go", 1.0), 1.0)
    assert d.phase == "reach" and d.proposals[-1][4] == "confirmed"
    reach = d.targets.copy()
    assert reach[1] == -0.5
    d.drive(1.1, np.zeros(7))  # not there yet
    assert d.phase == "reach"
    d.drive(2.0, reach)  # arrived: settles for 0.4 s
    d.drive(2.3, reach)
    assert d.phase == "reach"
    d.drive(2.45, reach)
    assert d.phase == "close" and list(d.targets[2:]) == [1.0] * 5
    d.drive(3.0, d.targets)
    d.drive(3.9, d.targets)
    assert d.phase == "lift" and d.targets[1] == 0.2


def test_no_undoes_opens_the_hand_and_clears_the_evidence_and_the_whole_set_is_back():
    d = design(n=4, threshold=1.5)
    d.shape(dec(0.1, 0.8), 0.0)
    d.shape(dec(0.1, 0.8), 0.1)
    d.hear(say("go", 0.5), 0.5)
    d.hear(say("no", 0.9), 0.9)
    assert d.phase == "selecting" and d.in_play == (0, 1, 2, 3) and d.chosen is None
    assert d.targets[1] == 0.0 and list(d.targets[2:]) == [0.0] * 5
    assert d.proposals[-1][4] == "undone" and d.undone == 1
    d.shape(dec(0.8, 0.1), 1.0)
    d.shape(dec(0.8, 0.1), 1.1)
    assert d.proposals[-1][:3] == [0.9, 1.1, 3]  # the new selection began at the "no"


def test_stop_holds_where_the_command_is_and_go_resumes_the_stage():
    d = design(threshold=1.0)
    d.shape(dec(0.1, 0.8), 0.0)
    d.hear(say("go", 0.5), 0.5)
    here = np.full(7, 0.1)
    d.drive(0.6, here)
    d.hear(say("stop", 0.7), 0.7)
    assert np.allclose(d.targets, here) and d.stopped
    d.shape(dec(0.8, 0.1), 0.8)  # no evidence while stopped
    assert d.evidence == 0.0
    d.hear(say("go", 1.0), 1.0)
    assert not d.stopped and d.phase == "reach" and d.targets[1] == -0.5


def test_voice_alone_go_proposes_the_candidate_nearest_the_hand_and_no_evidence_counts():
    d = design(n=3, use_decoder=False)
    d.shape(dec(0.99, 0.0), 0.0)
    d.shape(dec(0.99, 0.0), 0.1)
    assert d.phase == "selecting" and d.evidence_decisions == 0
    d.hear(say("go", 0.5), 0.5)
    assert (d.phase, d.chosen) == ("proposed", 1)  # base at 0: the middle one
    assert d.proposals[-1][3] == "default"


def test_dead_time_after_a_change_ignores_evidence():
    d = GoalSelect([plan(-0.5), plan(0.5)], targets, np.zeros(7), 1.0, dead_s=0.5)
    d.shape(dec(0.99, 0.0), 0.2)
    assert d.phase == "selecting" and d.evidence == 0.0
    d.shape(dec(0.99, 0.0), 0.6)
    assert d.phase == "proposed"


class _Bundle:
    def __init__(self, rows):
        self.manifest = {"selection": {"tradeoff": rows}}


def test_the_wearers_rule_is_the_most_bits_within_the_rest_budget():
    rows = [{"threshold": 2.0, "weighting": "none", "leak": 0.0, "bits_per_min": 5.0, "rest_false_per_min": 4.0, "accuracy": 0.9},
            {"threshold": 4.0, "weighting": "not_idle", "leak": 0.05, "bits_per_min": 3.0, "rest_false_per_min": 0.8, "accuracy": 0.9},
            {"threshold": 8.0, "weighting": "none", "leak": 0.1, "bits_per_min": 1.0, "rest_false_per_min": 0.1, "accuracy": 0.9}]
    rule = selection_rule_of(_Bundle(rows), 1.0)
    assert (rule["threshold"], rule["weighting"], rule["leak"], rule["within_budget"]) == (4.0, "not_idle", 0.05, True)
    assert selection_rule_of(_Bundle(rows), 5.0)["threshold"] == 2.0
    none_within = selection_rule_of(_Bundle(rows), 0.05)  # none within: the fewest false selections
    assert none_within["threshold"] == 8.0 and not none_within["within_budget"]
    assert selection_rule_of(object(), 1.0) is None


def test_not_idle_weighting_and_leak_shape_the_evidence():
    assert evidence_step(0.3, 0.1, 2.0, p_idle=0.6, weighting="not_idle") == pytest.approx(0.4 * math.log(3), rel=1e-4)
    d = GoalSelect([plan(-0.5), plan(0.5)], targets, np.zeros(7), 10.0, dead_s=0.0, leak=0.5)
    for k in range(20):  # e = 0.5 e + 2 tends to 4: never 10
        d.shape(dec(0.99, 0.0), 0.1 * k)
    assert d.phase == "selecting" and d.evidence == pytest.approx(4.0, rel=1e-3)
    with pytest.raises(BraveError):
        GoalSelect([plan(-0.5), plan(0.5)], targets, np.zeros(7), 1.0, weighting="louder")


class _Scene:
    plans = [plan(-0.5), plan(0.5)]
    plan_targets = staticmethod(targets)
    start = np.zeros(7)


def test_make_design_needs_candidates_and_a_threshold():
    control = GoalSelectControl(design="goal_select", ka=0.01)
    with pytest.raises(BraveError, match="candidates"):
        make_design(control, None, scene=None)
    with pytest.raises(BraveError, match="selection_threshold"):
        make_design(control, object(), scene=_Scene())
    d = make_design(control.model_copy(update={"selection_threshold": 3.0}), object(), scene=_Scene())
    assert d.threshold == 3.0 and d.use_decoder
    alone = make_design(control.model_copy(update={"ka": 0.0}), object(), scene=_Scene())
    assert not alone.use_decoder


# ------------------------------------------------------------ fine adjustment (the paper's law)
from brave_sim.control import JointLimits  # noqa: E402
from brave_sim.control.goal_selection import FINE_PHASES, YAW_OF_SIDE  # noqa: E402


def label(side, t):
    probs = {"left": 0.1, "right": 0.1, "idle": 0.1}
    probs[side] = 0.8
    return Decision(t, side, {"left": -1, "right": 1, "idle": 0}[side], 0.8, probs)


def proposed(ka=0.01, fine=True, limits=None):
    d = design(fine_adjust=fine, ka=ka, kh=0.12, limits=limits or JointLimits.default())
    for i in range(3):  # left evidence: candidate 1 (base 0.8) is proposed
        d.shape(dec(0.6, 0.2, 0.1 * i), 0.1 * i)
    assert (d.phase, d.chosen) == ("proposed", 1)
    return d


def test_left_turns_the_base_toward_the_larger_yaw_as_the_selection_reads_it():
    assert YAW_OF_SIDE == {"left": 1, "right": -1} and FINE_PHASES == ("proposed", "reach")
    assert split((0, 1)) == ((1,), (0,))  # the left half holds the larger yaw


def test_fine_adjustment_steps_the_base_by_ka_while_proposed_and_reaching_and_keeps_it_after():
    d = proposed(ka=0.01)
    out = d.shape(label("left", 1.0), 1.0)
    assert out.action == 0  # the HITL controller still gets nothing
    assert d.targets[0] == pytest.approx(0.81) and d.offset == pytest.approx(0.01)
    d.shape(label("right", 1.1), 1.1)
    d.shape(label("right", 1.2), 1.2)
    d.shape(label("idle", 1.3), 1.3)
    assert d.offset == pytest.approx(-0.01) and d.targets[0] == pytest.approx(0.79)
    d.hear(say("go"), 1.4)
    assert d.phase == "reach" and d.targets[0] == pytest.approx(0.79)  # the reach uses the adjusted bearing
    assert d.targets[1] == pytest.approx(-0.5)
    d.shape(label("right", 1.5), 1.5)
    assert d.offset == pytest.approx(-0.02)
    d._stage(1.6, "close")  # the grip closes: no more adjusting, the bearing kept
    d.shape(label("left", 1.7), 1.7)
    assert d.phase == "close" and d.targets[0] == pytest.approx(0.78) and d.offset == pytest.approx(-0.02)
    assert d.summary()["fine_adjust"] == {"offset_rad": -0.02, "steps": {"left": 1, "right": 3}, "ka": 0.01}
    assert d.travel.decoder_rad > 0


def test_fine_adjustment_is_clipped_to_the_base_range_and_restarts_with_each_proposal():
    limits = JointLimits.default().with_ranges(np.r_[-0.82, JointLimits.default().lower[1:]],
                                               np.r_[0.82, JointLimits.default().upper[1:]])
    d = proposed(ka=0.05, limits=limits)
    d.shape(label("left", 1.0), 1.0)
    assert d.targets[0] == pytest.approx(0.82) and d.offset == pytest.approx(0.02)
    d.hear(say("no"), 1.1)
    assert d.phase == "selecting"
    d.shape(label("left", 1.2), 1.2)  # selecting: no adjustment
    assert d.targets[0] == pytest.approx(0.82)
    for i in range(3):
        d.shape(dec(0.6, 0.2, 2.0 + 0.1 * i), 2.0 + 0.1 * i)
    assert d.phase == "proposed" and d.offset == 0.0 and d.targets[0] == pytest.approx(0.8)


def test_without_fine_adjustment_the_decisions_move_nothing_once_proposed():
    d = proposed(fine=False)
    d.shape(label("left", 1.0), 1.0)
    assert d.targets[0] == pytest.approx(0.8) and "fine_adjust" not in d.summary()


def test_fine_adjustment_waits_dead_s_after_the_proposal():
    plans = [plan(-0.8), plan(0.8)]
    d = GoalSelect(plans, targets, np.zeros(7), 3.0, clip=2.0, dead_s=0.5, fine_adjust=True, ka=0.01,
                   kh=0.1, limits=JointLimits.default())
    for i in range(3):
        d.shape(dec(0.6, 0.2, 0.5 + 0.1 * i), 0.5 + 0.1 * i)
    assert d.phase == "proposed"  # at 0.7 s
    d.shape(label("left", 0.9), 0.9)
    assert d.offset == 0.0
    d.shape(label("left", 1.2), 1.2)
    assert d.offset == pytest.approx(0.01)


def test_make_design_passes_fine_adjust_and_the_scene_limits():
    scene = type("Scene", (), {"plans": [plan(-0.5), plan(0.5)], "plan_targets": staticmethod(targets),
                               "start": np.zeros(7), "limits": JointLimits.default(),
                               "vision_errors": [0.01, -0.02]})()
    control = GoalSelectControl(design="goal_select", ka=0.02, selection_threshold=3.0, fine_adjust=True,
                                vision_error_rad=0.05)
    d = make_design(control, None, scene=scene)
    assert d.fine_adjust and d.ka == 0.02 and d.summary()["vision_error_rad"] == [0.01, -0.02]
    plain = make_design(GoalSelectControl(design="goal_select", ka=0.02, selection_threshold=3.0), None, scene=scene)
    assert not plain.fine_adjust and "vision_error_rad" not in plain.summary()
