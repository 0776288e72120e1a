"""A scripted grasp: the grasp_plan targets applied in sequence, no EEG, no user model.

The reference episode for tests, benchmarks and pictures: if this fails, the twin (not the
decoder or the user model) is at fault. `python -m research.twin.scripted --png docs/img/grasp.png`
renders the README frame; `--video grasp.mp4` records the whole episode.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from brave_sim.sim.kinematics import finger_vector, grasp_plan, plan_targets

#: (stage, seconds): turn and open, lower around the object, close, lift and hold.
STAGES: tuple[tuple[str, float], ...] = (("aim", 1.0), ("reach", 1.5), ("close", 1.0), ("lift", 3.0))


def run_scripted_grasp(backend, fingers_closed: dict | None = None, stages=STAGES,
                       tick: float = 1 / 15, on_tick=None) -> dict:
    """Drive a MujocoBackend through `stages` at the loop's tick; return its task status.

    `fingers_closed` ({finger: angle} or 5 angles) replaces the plan's grip (e.g. one-sided); `on_tick(backend)` is
    called after every tick (e.g. to capture video frames).
    """
    plan = grasp_plan(backend.physics)
    if fingers_closed is not None:
        plan["fingers_closed"] = finger_vector(fingers_closed)
    for stage, duration in stages:
        backend.command(plan_targets(plan, stage))
        for _ in range(round(duration / tick)):
            backend.advance(tick)
            if on_tick is not None:
                on_tick(backend)
    return backend.task_status()


def main(argv: list[str] | None = None) -> int:
    from brave_sim.backends.mujoco_backend import MujocoBackend
    from brave_sim.sim.render import FrameRecorder, render_png

    parser = argparse.ArgumentParser(prog="python -m research.twin.scripted", description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="cup", choices=("cup", "box"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--yaw", type=float, default=None, help="place the object at this bearing (rad)")
    parser.add_argument("--png", help="write the final frame here")
    parser.add_argument("--video", help="record the episode (.mp4 or .gif)")
    args = parser.parse_args(argv)

    backend = MujocoBackend(args.object, seed=args.seed)
    if args.yaw is not None:
        radius = float(np.hypot(*backend.physics.object_position()[:2]))
        backend.physics.set_object_pose((radius * math.cos(args.yaw), radius * math.sin(args.yaw)), args.yaw)
        backend.physics.forward()
    recorder = FrameRecorder(backend.physics, fps=15) if args.video else None  # one frame per tick
    stages = STAGES[:-1] + (("lift", 1.5),) if args.png and not args.video else STAGES
    status = run_scripted_grasp(backend, stages=stages,
                                on_tick=(lambda b: recorder.capture()) if recorder else None)
    print(status)
    if recorder:
        print("video:", recorder.save(args.video))
    if args.png:
        print("png:", render_png(backend.physics, args.png))
    return 0 if status["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
