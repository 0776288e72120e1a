import numpy as np
import pytest

from brave_sim.study.hitl_replay import replay_decisions


def dec(t, label, intent):
    return {"event": "decision", "t": t, "label": label, "intent": intent}


def test_without_corrections_executed_is_the_decoded_action():
    events = [dec(0.0, "left", "left"), dec(0.1, "right", "left"), dec(0.2, "idle", "idle")]
    out = replay_decisions(events, ka=0.03, kh=0.05)
    assert out.executed.tolist() == [-1, 1, 0]
    assert out.correct_without_hitl.tolist() == [True, False, True]
    assert out.correct_with_hitl.tolist() == [True, False, True]


def test_rejection_cancels_the_whole_action_and_vetoes_its_label():
    events = [dec(0.0, "right", "idle"), dec(0.1, "right", "idle"),
              {"event": "correction", "t": 0.15, "decoded": "right", "accepted": False},
              dec(0.2, "right", "idle"),   # vetoed: same label as the rejected one
              dec(0.3, "idle", "idle"),    # decoder changed its mind: veto lifted
              dec(0.4, "right", "idle")]   # moves again
    out = replay_decisions(events, ka=0.03, kh=0.05)
    # a log without undone_t: the whole run of "right" is undone, as HITLController does
    assert out.executed.tolist() == [0, 0, 0, 0, 1]
    assert out.cancelled.tolist() == [True, True, True, False, False]
    assert out.correct_with_hitl.sum() == 4 and out.correct_without_hitl.sum() == 1


def test_rejection_cancels_the_decisions_the_controller_names():
    events = [dec(0.0, "left", "idle"), dec(0.1, "right", "idle"), dec(0.2, "right", "idle"),
              {"event": "correction", "t": 0.25, "decoded": "right", "accepted": False,
               "undone_t": [0.1]}]
    out = replay_decisions(events, ka=0.03, kh=0.05)
    assert out.executed.tolist() == [-1, 0, 1]


def test_replay_matches_the_loops_own_count(tmp_path):
    """The study's replay of events.jsonl gives the loop's accuracy_with_hitl (the reference)."""
    from brave_sim.loop import run_episode
    from brave_sim.scenario import load_scenario
    from brave_sim.study.episode import read_events

    scenario = load_scenario("scenarios/sweep_ci.toml")
    summary = run_episode(scenario, tmp_path, seed=3, ka=0.04, kh=0.05, decoder__accuracy=0.6,
                          task__timeout_s=20.0, record__arm_events_hz=0)
    assert summary["rejections"] >= 1  # the case that used to differ
    out = replay_decisions(read_events(tmp_path / "events.jsonl"), 0.04, 0.05)
    assert len(out) == summary["decisions"]
    assert out.correct_with_hitl.mean() == pytest.approx(summary["accuracy_with_hitl"], abs=1e-6)
    assert int(out.cancelled.sum()) == summary["cancelled_decisions"]


def test_nudges_count_with_kh_and_define_what_the_user_wanted():
    events = [{"event": "nudge", "t": 0.05, "value": 1}, dec(0.1, "idle", "idle"),
              {"event": "nudge", "t": 0.15, "value": 1}, dec(0.2, "left", "idle")]
    out = replay_decisions(events, ka=0.03, kh=0.05)
    assert out.wanted.tolist() == [1, 1]
    assert out.executed.tolist() == [1, 1]          # 0.05 nudge outweighs 0.03 decoded step
    assert out.correct_with_hitl.tolist() == [True, True]
    # with K_h = 0 a nudge does nothing: what the user asked for is not done
    out0 = replay_decisions(events, ka=0.03, kh=0.0)
    assert out0.executed.tolist() == [0, -1]
    assert out0.correct_with_hitl.tolist() == [False, False]


def test_stop_freezes_and_mode_switch_clears_pending_state():
    events = [{"event": "stop", "t": 0.0}, dec(0.1, "left", "idle"), {"event": "go", "t": 0.15},
              {"event": "nudge", "t": 0.16, "value": -1}, {"event": "mode", "t": 0.17},
              dec(0.2, "right", "right")]
    out = replay_decisions(events, ka=0.03, kh=0.05)
    assert out.executed.tolist() == [0, 1]
    assert out.wanted.tolist() == [0, 1]
    assert isinstance(out.t, np.ndarray) and len(out) == 2


def test_no_hitl_gain_is_claimed_when_ka_is_zero():
    """With K_a = 0 the arm ignores the decoder: "with HITL" would count the zero gain, not a
    correction, so the episode reports no gain (and no curve for the session plot)."""
    from brave_sim.study.episode import measure_episode

    events = [dec(0.1 * i, "right", "idle") for i in range(6)] + [dec(0.6, "idle", "idle")]
    summary = {"success": False, "sim_time_s": 0.7}
    moving = measure_episode(summary, events, ka=0.02, kh=0.1)
    still = measure_episode(summary, events, ka=0.0, kh=0.1)
    assert moving["accuracy_without_hitl"] == still["accuracy_without_hitl"] == pytest.approx(1 / 7)
    assert moving["hitl_gain_points"] == pytest.approx(0.0) and "_curves" in moving
    assert np.isnan(still["hitl_gain_points"]) and np.isnan(still["accuracy_with_hitl"])
    assert "_curves" not in still
