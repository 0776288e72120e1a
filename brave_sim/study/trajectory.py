"""Joint trajectories of an episode, and the path measures per grasp phase.

The loop writes `{"event": "arm", "t", "positions", "grasped", "object_height"}` lines to
events.jsonl at `record.arm_events_hz` (the sweep asks for 50 Hz); the phases come from the
simulated user's `user_phase_done` events and the targets from the plan in the `start` event.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from brave_sim.metrics.episode import overshoot, path_efficiency

#: The user's grasp phases (brave_sim.sim.user.PHASES): phase -> (joint, plan key).
PHASE_TARGETS: dict[str, tuple[str, str]] = {
    "turn": ("base", "base"),
    "reach": ("elbow", "elbow_reach"),
    "grasp": ("fingers", "fingers_closed"),
    "lift": ("elbow", "elbow_lift"),
}
PHASE_ORDER = ("turn", "reach", "grasp", "lift")


@dataclass
class Trajectory:
    """Sampled arm state: times (n,), positions (n, 7) in JOINTS order, object held / height."""

    t: np.ndarray
    positions: np.ndarray
    held: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    object_height: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def joint(self, name: str) -> np.ndarray:
        """One joint's angle; "fingers" is the mean of the five finger joints."""
        if name == "base":
            return self.positions[:, 0]
        if name == "elbow":
            return self.positions[:, 1]
        if name == "fingers":
            return self.positions[:, 2:].mean(axis=1)
        raise KeyError(name)


def trajectory_from_events(events: list[dict]) -> Trajectory | None:
    """Joint angles (and grasp state, when logged) from the loop's `arm` events; None if absent."""
    arm = [e for e in events if e.get("event") == "arm" and "positions" in e]
    if not arm:
        return None
    t = np.asarray([e["t"] for e in arm], float)
    positions = np.asarray([e["positions"] for e in arm], float)
    if all("grasped" in e and "object_height" in e for e in arm):
        return Trajectory(t, positions, np.asarray([bool(e["grasped"]) for e in arm]),
                          np.asarray([e["object_height"] for e in arm], float))
    return Trajectory(t, positions)


def phase_windows(events: list[dict], end_t: float) -> dict[str, tuple[float, float]]:
    """(start, end) of each grasp phase the user worked on, from its `user_phase_done` events."""
    done = {}
    for e in events:
        if e.get("event") == "user_phase_done" and e.get("phase") in PHASE_TARGETS:
            done.setdefault(e["phase"], float(e["t"]))
    windows, start = {}, 0.0
    for phase in PHASE_ORDER:
        stop = done.get(phase)
        windows[phase] = (start, end_t if stop is None else stop)
        if stop is None:
            break  # later phases were never reached
        start = stop
    return windows


def path_metrics(traj: Trajectory, plan: dict, windows: dict[str, tuple[float, float]]) -> dict:
    """Path efficiency and overshoot (rad) per joint over the phases that moved it."""
    out: dict[str, float] = {}
    per_joint: dict[str, list[tuple[float, float, float]]] = {}
    for phase, (t0, t1) in windows.items():
        joint, key = PHASE_TARGETS[phase]
        if key not in plan or traj.t.size == 0:
            continue
        mask = (traj.t >= t0) & (traj.t <= t1)
        if mask.sum() < 2:
            continue
        x = traj.joint(joint)[mask]
        target = float(np.mean(plan[key])) if np.ndim(plan[key]) else float(plan[key])
        net = abs(float(x[-1] - x[0]))
        travelled = float(np.sum(np.abs(np.diff(x))))
        per_joint.setdefault(joint, []).append((net, travelled, overshoot(x, target)))
        eff = path_efficiency(x)
        out[f"path_efficiency_{phase}"] = eff
    for joint in ("base", "elbow", "fingers"):
        parts = per_joint.get(joint, [])
        net = sum(p[0] for p in parts)
        travelled = sum(p[1] for p in parts)
        out[f"path_efficiency_{joint}"] = (min(1.0, net / travelled) if travelled > 1e-6 else math.nan)
        shoots = [p[2] for p in parts if math.isfinite(p[2])]
        out[f"overshoot_{joint}_rad"] = max(shoots) if shoots else math.nan
    return out


def count_drops(traj: Trajectory, lift_m: float = 0.01) -> int:
    """Times the object, once lifted in the hand (held, `lift_m` above its start), fell back
    down (below half that height) without being held. Contact flicker in the grip is not a drop."""
    if traj.held.size < 2 or traj.object_height.size != traj.held.size:
        return 0
    rest = float(traj.object_height[0])
    drops, lifted = 0, False
    for held, height in zip(traj.held, traj.object_height):
        if held and height > rest + lift_m:
            lifted = True
        elif lifted and not held and height < rest + lift_m / 2:
            drops += 1
            lifted = False
    return drops
