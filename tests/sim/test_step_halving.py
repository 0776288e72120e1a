"""Step halving with the simulated user (a model): the user learns the step from what the arm
shows, and a voice-alone episode on the twin converges where a fixed large K_h hops."""
import json
from pathlib import Path

import numpy as np
import pytest

from brave_sim.loop import run_episode
from brave_sim.scenario import load_scenario
from brave_sim.sim.user import NUDGE_SETTLE_S, Observation, SimulatedUser, UserSettings

ROOT = Path(__file__).resolve().parents[2]
PLAN = {"base": 0.5, "elbow_reach": 0.8, "fingers_closed": [1.0] * 5, "elbow_lift": 0.5}


class _Voice:
    """A voice channel that takes 0.5 s per word (what the user needs of it here)."""

    def say(self, word, t):
        return t + 0.5


def _seen(user, t, base):
    user.observe(Observation(t, np.array([base, 0.5, 0, 0, 0, 0, 0], float), "base", False))


def test_user_takes_the_step_it_saw_not_the_calibrated_one():
    settings = UserSettings(reaction_delay_s=0.0, perception_noise_rad=0.0, nudge_step_rad=0.2,
                            step_from_arm=True, tolerance_rad=0.04)
    user = SimulatedUser(PLAN, _Voice(), settings)
    _seen(user, 0.0, 0.0)
    user.act(0.0)
    assert user._nudge_step() == pytest.approx(0.2)  # nothing seen yet: K_h as calibrated
    assert user._say(settings.nudge_plus, 0.0)
    land = 0.5 + settings.expect_latency_s + NUDGE_SETTLE_S
    _seen(user, land + 0.01, 0.07)  # the arm moved 0.07 (the controller's state is not read)
    user.act(land + 0.01)
    assert user._nudge_step() == pytest.approx(0.07)


def test_a_nudge_not_heard_teaches_nothing():
    settings = UserSettings(reaction_delay_s=0.0, perception_noise_rad=0.0, nudge_step_rad=0.2,
                            step_from_arm=True, tolerance_rad=0.04)
    user = SimulatedUser(PLAN, _Voice(), settings)
    _seen(user, 0.0, 0.0)
    user.act(0.0)
    user._say(settings.nudge_plus, 0.0)
    _seen(user, 3.0, 0.0)
    user.act(3.0)
    assert user._nudge_step() == pytest.approx(0.2)


def _voice_alone(halving, tmp_path):
    sc = load_scenario(ROOT / "scenarios/sweep_synthetic.toml")
    out = tmp_path / f"halving_{halving}"
    summary = run_episode(sc, out_dir=out, seed=101, control__ka=0.0, control__kh=0.2,
                          control__nudge_halving=halving)
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    return summary, events


def test_voice_alone_halving_converges_where_fixed_large_kh_hops(tmp_path):
    fixed, fixed_events = _voice_alone(False, tmp_path)
    halved, halved_events = _voice_alone(True, tmp_path)
    turned = lambda evs: any(e["event"] == "user_phase_done" and e.get("phase") == "turn" for e in evs)
    # K_h 0.2 is five times the 0.04 tolerance: the base hops over its target for ever
    assert not fixed["success"] and fixed["user_phase"] == "turn" and not turned(fixed_events)
    # halving: the base settles within the tolerance, and the grasp completes
    assert turned(halved_events) and halved["success"]
    assert halved["nudges_halved"] > 0 and halved["nudge_step_min"] < 0.2
    steps = [e["step"] for e in halved_events if e["event"] == "nudge"]
    assert min(steps) >= 0.2 * 0.125 - 1e-9 and max(steps) == pytest.approx(0.2)
