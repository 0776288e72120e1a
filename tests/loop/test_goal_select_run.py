"""Goal selection in whole episodes on the twin: the brain chooses, the arm carries it out.

The decoder is the confusion model and the voice the flat-rate model (both models, named so in
every summary); the user is the choosing user (a model)."""
import numpy as np
import pytest

pytest.importorskip("brave_sim.backends.mujoco_backend")

from brave_sim.backends.mujoco_backend import MujocoBackend  # noqa: E402
from brave_sim.loop import run_episode  # noqa: E402
from brave_sim.scenario import scenario_from_dict  # noqa: E402

SWAPPED = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # says left for right and back


def scenario(candidates=3, ka=0.01, confusion=None, timeout=40.0, threshold=4.0):
    decoder = {"kind": "simulated", "accuracy": 1.0}
    if confusion is not None:
        decoder["confusion"] = confusion
    return scenario_from_dict({
        "name": "goal_select_test",
        "task": {"object": "cup", "candidates": candidates, "timeout_s": timeout},
        "control": {"design": "goal_select", "ka": ka, "selection_threshold": threshold},
        "eeg": {"source": "none"},
        "decoder": decoder,
        "voice": {"kind": "simulated", "accuracy": 1.0, "rejection_rate": 0.0, "directions": False},
        "record": {"rerun": False, "video": False},
    }, "test")


def test_a_reliable_decoder_chooses_the_goal_among_three_and_the_autonomy_grasps_it():
    s = run_episode(scenario(3), seed=4)
    assert s["success"], s["reason"]
    g = s["goal_selection"]
    assert g["candidates"] == 3 and g["first_proposal_right"] and g["grasp_chosen_by"] == "brain"
    assert g["brain_right"] == g["brain_proposals"] >= 1 and g["undone"] == 0
    assert s["user"] == "simulated choosing user (model)"
    assert s["control_design"]["design"] == "goal_select"
    assert len(s["control_design"]["choices"]) >= 1


def test_a_decoder_that_swaps_the_sides_is_undone_by_no_and_never_grasps():
    s = run_episode(scenario(2, confusion=SWAPPED, timeout=12.0), seed=1)
    assert not s["success"] and s["reason"] != "lifted the wrong object"
    g = s["goal_selection"]
    assert g["undone"] >= 2 and g["brain_right"] == 0 and g["brain_proposals"] >= 2
    assert s["control_design"]["undone"] == g["undone"]


def test_voice_alone_grasps_the_default_pick_only_when_it_is_the_goal():
    outcomes = []
    for seed in range(4):
        s = run_episode(scenario(2, ka=0.0, timeout=15.0), seed=seed)
        backend = MujocoBackend(seed=seed, candidates=2)
        yaws = np.arctan2(*backend.candidate_positions()[:, 1::-1].T)
        nearest_home = int(np.argmin(np.abs(yaws)))  # the arm starts facing straight ahead
        outcomes.append((s["success"], nearest_home == backend.task.target_index))
        assert s["goal_selection"]["brain_proposals"] == 0
    assert all(success == is_goal for success, is_goal in outcomes)
    assert {is_goal for _, is_goal in outcomes} == {True, False}  # both cases met in these seeds


def test_lifting_another_candidate_fails_the_task():
    backend = MujocoBackend(seed=0, candidates=2)
    physics = backend.physics
    a = physics._index["distractor_qpos"][0]
    physics.data.qpos[a + 2] += 0.04  # a distractor in the air
    physics.forward()
    backend.task.update_status(physics)
    status = backend.task_status()
    assert status["failed"] and status["reason"] == "lifted the wrong object"


# ------------------------------------------------------------ vision error and fine adjustment
def seen_wrong(sigma=0.1, fine=False, timeout=20.0):
    s = scenario(2, timeout=timeout)
    return s.with_overrides(control__vision_error_rad=sigma, control__fine_adjust=fine)


def test_the_vision_error_moves_the_plans_only_and_draws_from_its_own_stream():
    from brave_sim.loop.parts import goal_scene_for
    from brave_sim.sim.kinematics import grasp_plan

    backend = MujocoBackend(seed=4, candidates=2)
    exact = goal_scene_for(backend, scenario(2), 4)
    truth = [grasp_plan(backend.physics, p) for p in backend.candidate_positions()]
    assert exact.plans == truth and exact.vision_errors == [0.0, 0.0]
    off = goal_scene_for(backend, seen_wrong(0.1), 4)
    assert off.bearings == exact.bearings and all(e != 0 for e in off.vision_errors)
    for plan, bearing, error in zip(off.plans, off.bearings, off.vision_errors):
        assert plan["base"] == pytest.approx(bearing + error, abs=1e-9)
    assert goal_scene_for(backend, seen_wrong(0.1), 4).vision_errors == off.vision_errors  # seeded
    # the decoder, voice and user draw as before: the same choices at the same times
    assert (run_episode(seen_wrong(0.1, timeout=2.0), seed=4)["control_design"]["choices"]
            == run_episode(scenario(2, timeout=2.0), seed=4)["control_design"]["choices"])


def test_a_plan_off_the_cup_by_the_vision_error_misses_and_fine_adjustment_brings_the_hand_to_it():
    missed = run_episode(seen_wrong(0.1), seed=4)
    goal = missed["goal_selection"]["goal"]
    error = missed["control_design"]["vision_error_rad"][goal]
    assert abs(error) > 0.06  # beyond the cup's ±0.04 rad (docs/twin.md)
    assert not missed["success"] and missed["goal_selection"]["grasp_chosen_by"] is None
    assert missed["goal_selection"]["first_proposal_right"]  # the brain chose right: the autonomy missed
    adjusted = run_episode(seen_wrong(0.1, fine=True), seed=4)
    assert adjusted["success"], adjusted["reason"]
    fine = adjusted["control_design"]["fine_adjust"]
    assert np.sign(fine["offset_rad"]) == -np.sign(error)  # toward the true cup
    assert abs(fine["offset_rad"] + error) < 0.04
