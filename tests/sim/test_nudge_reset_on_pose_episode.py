"""The round-4b options wired through the loop: control.nudge_reset_on_pose reaches the
controller (a nudge after a pose word takes K_h again), user.nudge_after_landing reaches the
simulated user's settings."""
import json
from pathlib import Path

import pytest

from brave_sim.loop import run_episode
from brave_sim.scenario import load_scenario
from brave_sim.sim.user import UserSettings

ROOT = Path(__file__).resolve().parents[2]
KH = 0.2


def _nudges_after_poses(reset_on_pose: bool, tmp_path) -> list[float]:
    sc = load_scenario(ROOT / "scenarios/sweep_synthetic.toml")
    out = tmp_path / f"pose_{reset_on_pose}"
    run_episode(sc, out_dir=out, seed=121, control__ka=0.0, control__kh=KH,
                control__nudge_halving=True, user__accept_after_landing=True,
                control__nudge_reset_on_pose=reset_on_pose)
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    after, seen_pose = [], False
    for e in events:
        if e["event"] == "pose":
            seen_pose = True
        elif e["event"] == "nudge" and seen_pose:
            after.append(e["step"])
            seen_pose = False
    return after


def test_a_nudge_after_a_pose_word_takes_kh_again(tmp_path):
    steps = _nudges_after_poses(True, tmp_path)
    assert steps and all(s == pytest.approx(KH) for s in steps)


def test_default_keeps_the_halved_step_across_a_pose(tmp_path):
    # this episode halves the elbow's step while placing it for the grasp, then grips
    steps = _nudges_after_poses(False, tmp_path)
    assert steps and min(steps) < KH


def test_user_option_reaches_the_user_settings():
    sc = load_scenario(ROOT / "scenarios/sweep_synthetic.toml").with_overrides(
        user__nudge_after_landing=True)
    assert UserSettings(**sc.user.model_dump()).nudge_after_landing is True
    assert load_scenario(ROOT / "scenarios/sweep_synthetic.toml").user.nudge_after_landing is False
