"""How far off the base and elbow may be and the twin still grasps: the scripted grasp (ideal
user, no decoder) with the plan's base yaw and reach elbow offset, 6 placements each. What a
trained user learns as 'close enough' (user.tolerance_rad).

    nice -n 10 .venv/bin/python -m research.study.grasp_tolerance
"""
import numpy as np
from brave_sim.backends.mujoco_backend import MujocoBackend
from brave_sim.sim.kinematics import grasp_plan, plan_targets
from research.twin.scripted import STAGES
res = {}
for db in (0.0, 0.03, 0.05, 0.07, 0.1):
    for de in (0.0, 0.03, -0.03, 0.05, -0.05):
        ok = 0
        for seed in range(6):
            b = MujocoBackend("cup", seed=seed)
            plan = grasp_plan(b.physics)
            sign = 1 if seed % 2 else -1
            plan["base"] += sign * db
            plan["elbow_reach"] += de
            for stage, dur in STAGES:
                b.command(plan_targets(plan, stage))
                for _ in range(round(dur * 15)):
                    b.advance(1 / 15)
            ok += bool(b.task_status()["success"])
            b.close()
        res[(db, de)] = ok
        print(f"base off {db:.2f} elbow off {de:+.2f}: {ok}/6", flush=True)
