"""The grasp task: a scripted grasp succeeds; one-sided and weak grips do not hold."""
import json

import numpy as np
import pytest

from brave_sim.backends.mujoco_backend import MujocoBackend
from brave_sim.interfaces import FINGERS
from brave_sim.sim import grasp, grasp_plan, plan_targets
from brave_sim.sim.kinematics import FIRM_GRIP

from research.twin.scripted import run_scripted_grasp as scripted_grasp


@pytest.mark.parametrize("object", ["cup", "box"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scripted_grasp_lifts_and_holds(object, seed):
    backend = MujocoBackend(object, seed=seed)
    status = scripted_grasp(backend)
    assert status["success"] and not status["failed"], status
    assert status["max_height"] >= 0.08
    assert status["held_s"] >= 1.0 - 1e-6
    physics = backend.physics
    contacts = physics.fingertip_contacts()
    assert contacts["thumb"] and sum(contacts.values()) >= 3  # thumb against several fingers
    assert physics.object_grasped() and not physics.object_on_table()
    assert np.linalg.norm(physics.hand_position() - physics.object_position()) < 0.06


@pytest.mark.parametrize("object", ["cup", "box"])
def test_scripted_grasp_also_succeeds_at_a_coarse_timestep(object):
    status = scripted_grasp(MujocoBackend(object, seed=5, physics_dt=0.005))
    assert status["success"], status


def test_grasp_plan_aims_at_the_object():
    backend = MujocoBackend("cup", seed=4)
    physics = backend.physics
    plan = grasp_plan(physics)
    x, y, _ = physics.object_position()
    assert plan["base"] == pytest.approx(np.arctan2(y, x))
    assert plan["elbow_reach"] < plan["elbow_lift"]  # lowering reaches, raising lifts
    assert len(plan["fingers_closed"]) == len(FINGERS) == len(plan["fingers_open"])
    assert all(closed > 1.0 for closed in plan["fingers_closed"])
    json.dumps(plan)  # plain numbers: the loop logs the plan
    backend.command(plan_targets(plan, "reach"))
    backend.advance(2.5)
    # the open hand is around the object: palm just above it, grip centre over it
    assert 0.0 < physics.palm_bottom_position()[2] - physics.object_top_height() < 0.02
    assert np.linalg.norm(physics.hand_position()[:2] - physics.object_position()[:2]) < 0.015
    assert abs(physics.object_height()) < 0.003  # reaching did not disturb it


def _only(fingers):
    return {f: (FIRM_GRIP[f] if f in fingers else 0.0) for f in FINGERS}


@pytest.mark.parametrize("object", ["cup", "box"])
@pytest.mark.parametrize("grip", [_only({"thumb"}), _only(set(FINGERS) - {"thumb"})],
                         ids=["thumb-only", "fingers-without-thumb"])
def test_one_sided_grip_never_lifts_the_object(object, grip):
    status = scripted_grasp(MujocoBackend(object, seed=1), fingers_closed=grip)
    assert not status["success"]
    assert status["max_height"] < 0.02, status


@pytest.mark.parametrize("object", ["cup", "box"])
def test_weak_grip_slips_and_drops(object):
    """Servos at 30 % of their stall torque (a flat battery): the object lifts, then slips."""
    backend = MujocoBackend(object, seed=1)
    backend.physics.model.actuator_forcerange[2:] *= 0.3
    status = scripted_grasp(backend)
    assert not status["success"]
    assert status["failed"] and status["reason"].startswith("dropped"), status


def test_opening_the_hand_in_the_air_is_a_drop():
    backend = MujocoBackend("cup", seed=0)
    stages = (("aim", 1.0), ("reach", 1.5), ("close", 1.0), ("lift", 0.9))
    status = scripted_grasp(backend, stages=stages)
    assert not status["success"] and status["lifted_height"] > 0.03
    backend.command(np.r_[backend.targets()[:2], np.zeros(5)])
    backend.advance(1.0)
    status = backend.task_status()
    assert status["failed"] and status["reason"].startswith("dropped"), status
    backend.advance(0.5)
    assert backend.task_status()["reason"] == status["reason"]  # the verdict is latched


def test_idle_arm_times_out():
    backend = MujocoBackend("box", seed=0, time_limit=1.0)
    backend.advance(1.05)
    status = backend.task_status()
    assert status["failed"] and status["reason"] == "timeout"


def test_episodes_place_the_object_within_reach_and_vary_with_the_seed():
    positions = [MujocoBackend("cup", seed=s).physics.object_position() for s in range(5)]
    radii = [np.hypot(*p[:2]) for p in positions]
    assert np.ptp(radii) < 0.02 and 0.25 < np.mean(radii) < 0.36
    assert len({round(float(p[1]), 4) for p in positions}) == 5


def test_dm_control_environment_runs_a_grasp_to_success():
    env = grasp("cup", time_limit=10.0, random=2)
    timestep = env.reset()
    assert set(timestep.observation) == {
        "joint_angles", "joint_velocities", "object_position", "object_height", "contacts"}
    assert env.action_spec().shape == (7,)
    plan = grasp_plan(env.physics)
    rewards = []
    for stage, duration in (("aim", 1.0), ("reach", 1.5), ("close", 1.0), ("lift", 3.0)):
        for _ in range(int(duration / env.control_timestep())):
            timestep = env.step(plan_targets(plan, stage))
            rewards.append(timestep.reward)
            if timestep.last():
                break
        if timestep.last():
            break
    assert timestep.last() and timestep.discount == 1.0
    assert env.task.status(env.physics)["success"]
    assert max(rewards) == 1.0 and rewards[0] == 0.0
