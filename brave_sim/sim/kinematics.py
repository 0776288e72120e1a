"""Where a person would aim the arm to grasp the object: the targets of a scripted grasp.

The arm has one vertical plane of reach per base angle, so a grasp is: turn the base toward
the object, lower the elbow until the open palm sits just above the object (thumb behind it,
fingers beyond it), close the digits, raise the elbow. The angles come from the model itself
(forward kinematics on a scratch copy of the state), never from hand-measured constants.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

from brave_sim.interfaces import FINGERS, JOINTS

#: Gap left between the palm's underside and the object's top when reaching (m).
PALM_CLEARANCE_M = 0.008
#: How far the plan lifts the object (m): the task needs 5 cm, the plan aims for more.
LIFT_HEIGHT_M = 0.10

#: Finger targets of a firm grip. Every digit is commanded past the angle where it meets the
#: object, so its servo squeezes; the thumb, one against four, is commanded deepest.
FIRM_GRIP: dict[str, float] = {"thumb": 1.85, "index": 1.6, "middle": 1.6, "ring": 1.6, "little": 1.6}
OPEN_HAND: dict[str, float] = {f: 0.0 for f in FINGERS}


def _palm_height(physics, base: float, elbow: float, scratch: mujoco.MjData) -> float:
    m = physics.model.ptr
    idx = physics._index
    scratch.qpos[:] = physics.data.qpos
    scratch.qpos[idx["qpos"][0]] = base
    scratch.qpos[idx["qpos"][1]] = elbow
    for k in range(2, len(JOINTS)):
        scratch.qpos[idx["qpos"][k]] = 0.0
    mujoco.mj_kinematics(m, scratch)
    return float(scratch.site_xpos[idx["palm_site"]][2])


def elbow_for_palm_height(physics, base: float, height: float) -> float:
    """Elbow angle (rad) that puts the palm's underside at `height` (bisection; the palm rises
    monotonically with the elbow over its working range)."""
    m = physics.model.ptr
    scratch = mujoco.MjData(m)
    lo, hi = (float(v) for v in physics.ctrl_ranges()[JOINTS.index("elbow")])
    hi = min(hi, math.pi / 2 - 0.35)  # keep to the branch where the palm rises with the elbow
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if _palm_height(physics, base, mid, scratch) < height:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def grasp_plan(physics, position=None) -> dict:
    """Joint targets for grasping the object where it now is (`position`: an upright object
    like it standing there instead, e.g. another candidate of a goal-selection scene).

    Returns {"base": yaw toward the object, "elbow_reach": elbow angle with the open hand around
    the object, "elbow_lift": elbow angle that lifts it LIFT_HEIGHT_M, "fingers_closed": the 5
    finger angles of a firm grip (list, FINGERS order: thumb, index, middle, ring, little),
    "fingers_open": 5 zeros, "elbow_home": a safe carrying angle}. Plain floats and lists, so
    the plan can be logged as JSON.
    """
    if position is None:
        obj = physics.object_position()
        top = physics.object_top_height()
    else:
        obj = np.asarray(position, float)
        top = float(obj[2]) + physics.object_rest_height
    base = math.atan2(obj[1], obj[0])
    reach = elbow_for_palm_height(physics, base, top + PALM_CLEARANCE_M)
    lift = elbow_for_palm_height(physics, base, top + PALM_CLEARANCE_M + LIFT_HEIGHT_M)
    return {
        "base": float(base),
        "elbow_reach": reach,
        "elbow_lift": lift,
        "elbow_home": 0.0,
        "fingers_closed": finger_vector(FIRM_GRIP),
        "fingers_open": finger_vector(OPEN_HAND),
    }


def finger_vector(angles) -> list[float]:
    """Five finger angles in FINGERS order, from a {finger: angle} dict or a sequence of 5."""
    if isinstance(angles, dict):
        return [float(angles[f]) for f in FINGERS]
    values = [float(a) for a in angles]
    if len(values) != len(FINGERS):
        raise ValueError(f"expected {len(FINGERS)} finger angles, got {len(values)}")
    return values


def plan_targets(plan: dict, stage: str) -> np.ndarray:
    """The (7,) JOINTS-order target of one stage of a scripted grasp:
    "aim" (turn, hand open and high), "reach", "close", "lift"."""
    fingers = plan["fingers_closed"] if stage in ("close", "lift") else plan["fingers_open"]
    elbow = {"aim": plan["elbow_home"], "reach": plan["elbow_reach"],
             "close": plan["elbow_reach"], "lift": plan["elbow_lift"]}[stage]
    return np.array([plan["base"], elbow] + finger_vector(fingers), dtype=float)
