"""What a run leaves behind: a line-by-line event log and a rerun recording.

`EventLog` writes DIR/events.jsonl and flushes every line, so a killed run still leaves a
readable log. `RerunRecorder` writes DIR/recording.rrd (rerun-sdk 0.41) on the `sim_time`
timeline: EEG raw and filtered per channel, decoder probabilities and action, mode, joint
target / smoothed / actual per joint, object height, and the arm in 3D.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from brave_sim.interfaces import CLASSES, JOINTS

TIMELINE = "sim_time"


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return str(value)


def jsonable(mapping: dict | None) -> dict:
    """A status or fault dict with its numpy scalars as plain numbers, for the event log."""
    return {str(k): (v.item() if isinstance(v, np.generic) else v) for k, v in (mapping or {}).items()}


class EventLog:
    """Append-only JSON-lines log; keeps the events in memory too (for the summary)."""

    def __init__(self, path: Path | None = None):
        self.path = path
        self.events: list[dict] = []
        self._file = open(path, "w", encoding="utf-8") if path is not None else None

    def log(self, event: dict) -> None:
        if isinstance(event.get("t"), float):
            event = dict(event, t=round(event["t"], 6))  # tick arithmetic leaves 3.3000000000000003
        self.events.append(event)
        if self._file is not None:
            self._file.write(json.dumps(event, default=_plain) + "\n")
            self._file.flush()

    def count(self, name: str) -> int:
        return sum(1 for e in self.events if e.get("event") == name)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


class EpisodeRecording:
    """What each tick leaves behind besides the decisions: the arm's events at
    `arm_events_hz`, the rerun recording's mode, joints and 3D arm (at `arm_rate_hz`), and the
    video's frames at `video_fps`. `recorder` (RerunRecorder) and `frames` may be None."""

    def __init__(self, events: EventLog, recorder=None, frames=None, *, arm_rate_hz: float,
                 arm_events_hz: float, video_fps: float, shadow: bool = False):
        from brave_sim.clock import Every

        self.events, self.recorder, self.frames, self.shadow = events, recorder, frames, shadow
        self._arm = Every(1.0 / arm_rate_hz)
        self._arm_events = Every(1.0 / arm_events_hz) if arm_events_hz > 0 else None
        self._frames = Every(1.0 / video_fps)
        self._mode: tuple[str, bool] | None = None

    def follow_mode(self, t: float, mode: str, stopped: bool, index: int) -> None:
        """The controller's mode (and whether it is stopped) on the timeline, when it changes."""
        if self._mode == (mode, stopped):
            return
        self._mode = (mode, stopped)
        if self.recorder is not None:
            self.recorder.mode(t, mode + (" (stopped)" if stopped else ""), index)

    def after_move(self, t: float, dt: float, targets, smoothed, state, physics) -> None:
        """The tick that started at `t` moved the arm to `state` (stamped t + dt)."""
        if self.recorder is not None:
            self.recorder.joints(t + dt, targets, smoothed, state.positions)
            if self._arm.due(t) and physics is not None:
                self.recorder.arm(t + dt, physics.body_poses(), physics.geom_shapes())
                self.recorder.object_height(t + dt, physics.object_height())
        if self._arm_events is not None and self._arm_events.due(t):
            event = {"event": "arm", "t": t + dt, "positions": np.round(state.positions, 5).tolist(),
                     "targets": np.round(targets, 5).tolist()}
            if physics is not None:
                event["grasped"] = bool(physics.object_grasped())
                event["object_height"] = round(float(physics.object_height()), 5)
                if self.shadow:
                    event["shadow"] = True  # grasped / object_height: the shadow twin's, not seen
            self.events.log(event)
        if self.frames is not None and self._frames.due(t):
            self.frames.capture()


def _time_column(rr, seconds):
    """A `sim_time` index column from seconds, converted in one numpy pass (rerun converts a
    Python list element by element, which cost more than the whole loop's physics)."""
    nanos = np.round(np.asarray(seconds, float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=nanos.astype("timedelta64[ns]"))


_JOINT_SERIES = tuple(f"joints/{joint}/{kind}" for kind in ("target", "smoothed", "actual")
                      for joint in JOINTS)


def _xyzw(quat_wxyz) -> list[float]:
    w, x, y, z = (float(v) for v in quat_wxyz)
    return [x, y, z, w]


def _shape_archetype(rr, geom: dict):
    """The rerun primitive for one MuJoCo geom (sizes follow MuJoCo's conventions)."""
    kind, size = str(geom["type"]), np.asarray(geom["size"], float)
    rgba = np.asarray(geom.get("rgba", (0.7, 0.7, 0.7, 1.0)), float)
    color = [(np.clip(rgba, 0, 1) * 255).astype(np.uint8).tolist()]
    if kind == "box":
        return rr.Boxes3D(half_sizes=[size[:3]], colors=color)
    if kind == "sphere":
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=color)
    if kind == "ellipsoid":
        return rr.Ellipsoids3D(half_sizes=[size[:3]], colors=color)
    if kind == "capsule":
        half = float(size[1])
        return rr.Capsules3D(lengths=[2 * half], radii=[size[0]],
                             translations=[[0.0, 0.0, -half]], colors=color)
    if kind == "cylinder":
        return rr.Cylinders3D(lengths=[2 * float(size[1])], radii=[size[0]], colors=color)
    if kind == "plane":
        extent = [size[0] or 1.0, size[1] or 1.0, 0.001]
        return rr.Boxes3D(half_sizes=[extent], colors=color)
    # meshes and anything else: a box of the geom's bounding half sizes
    return rr.Boxes3D(half_sizes=[np.resize(size, 3)], colors=color)


class RerunRecorder:
    """One rerun RecordingStream per run (no global recording), saved to an .rrd file.

    Time series are buffered and sent as columns (`send_columns`) once per `flush_s` of
    simulated time: one call per entity per second instead of one `log` per sample keeps
    recording from dominating the loop.
    """

    def __init__(self, path: Path, ch_names: tuple[str, ...] = (), name: str = "brave-run",
                 recording_id: str | None = None, flush_s: float = 5.0):
        import rerun as rr

        self.rr = rr
        self.path = Path(path)
        self.rec = rr.RecordingStream("brave_sim", recording_id=recording_id or name)
        self.rec.save(str(self.path))
        self.ch_names = tuple(ch_names)
        self.flush_s = float(flush_s)
        self._scalars: dict[str, tuple[list, list]] = {}
        self._eeg: dict[str, tuple[list, list]] = {}
        self._poses: dict[str, tuple[list, list, list]] = {}
        self._joint_times: list[float] = []
        self._joint_rows: list[np.ndarray] = []  # target, smoothed, actual of every joint
        self._last_flush = 0.0
        self._shapes_logged = False

    # ------------------------------------------------------------ buffering
    def _scalar(self, entity: str, t: float, value: float) -> None:
        times, values = self._scalars.setdefault(entity, ([], []))
        times.append(float(t))
        values.append(float(value))

    def _maybe_flush(self, t: float) -> None:
        if t - self._last_flush >= self.flush_s:
            self.flush()
            self._last_flush = t

    def flush(self) -> None:
        """Send everything buffered so far."""
        rr, rec = self.rr, self.rec
        if self._joint_times:
            index = [_time_column(rr, self._joint_times)]
            rows = np.asarray(self._joint_rows)
            for k, entity in enumerate(_JOINT_SERIES):
                rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=rows[:, k]))
            self._joint_times.clear()
            self._joint_rows.clear()
        for entity, (times, values) in self._scalars.items():
            if times:
                rec.send_columns(entity, indexes=[_time_column(rr, times)],
                                 columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
                times.clear()
                values.clear()
        for entity, (times, blocks) in self._eeg.items():
            if times:
                rec.send_columns(entity, indexes=[_time_column(rr, np.concatenate(times))],
                                 columns=rr.Scalars.columns(scalars=np.concatenate(blocks)))
                times.clear()
                blocks.clear()
        for entity, (times, positions, quats) in self._poses.items():
            if times:
                rec.send_columns(entity, indexes=[_time_column(rr, times)],
                                 columns=rr.Transform3D.columns(
                                     translation=np.asarray(positions, float),
                                     quaternion=np.asarray(quats, float)[:, [1, 2, 3, 0]]))
                times.clear()
                positions.clear()
                quats.clear()

    # ------------------------------------------------------------ what the loop logs
    def eeg(self, kind: str, data: np.ndarray, timestamps: np.ndarray, ch_names=None) -> None:
        """A chunk of EEG (channels x samples, µV) under eeg/<kind>/<channel>."""
        if data.size == 0:
            return
        names = ch_names or self.ch_names or tuple(f"ch{i}" for i in range(data.shape[0]))
        stamps = np.asarray(timestamps, float)
        for i, ch in enumerate(names):
            times, blocks = self._eeg.setdefault(f"eeg/{kind}/{ch}", ([], []))
            times.append(stamps)
            blocks.append(np.asarray(data[i], float))

    def decision(self, t: float, decision, intent: str) -> None:
        for label in CLASSES:
            self._scalar(f"decoder/probability/{label}", t,
                         float(decision.probabilities.get(label, 0.0)))
        self._scalar("decoder/action", t, float(decision.action))
        self._scalar("user/intent", t, float({"left": -1, "right": 1}.get(intent, 0)))

    def text(self, t: float, entity: str, text: str) -> None:
        self.rec.set_time(TIMELINE, duration=float(t))
        self.rec.log(entity, self.rr.TextLog(text))

    def mode(self, t: float, mode: str, index: int) -> None:
        self.text(t, "control/mode", mode)
        self._scalar("control/mode_index", t, float(index))

    def joints(self, t: float, target: np.ndarray, smoothed: np.ndarray, actual: np.ndarray) -> None:
        self._joint_times.append(float(t))
        self._joint_rows.append(np.concatenate([target, smoothed, actual]).astype(float))
        self._maybe_flush(t)

    def voice_level(self, t: float, db: float) -> None:
        """A live input device's loudest block of the last second, in dBFS."""
        self._scalar("voice/level_db", t, db)

    def object_height(self, t: float, height: float) -> None:
        self._scalar("task/object_height", t, height)

    def arm(self, t: float, body_poses: dict, geom_shapes: list[dict] | None = None) -> None:
        """Body transforms (world frame) under world/<body>; geoms logged once, statically."""
        rr = self.rr
        if not self._shapes_logged and geom_shapes is not None:
            for i, geom in enumerate(geom_shapes):
                name = geom.get("name") or f"geom{i}"
                entity = f"world/{geom['body']}/{name}"
                pos = np.asarray(geom.get("pos", (0, 0, 0)), float)
                quat = geom.get("quat", (1, 0, 0, 0))
                self.rec.log(entity, rr.Transform3D(translation=pos,
                                                    quaternion=rr.Quaternion(xyzw=_xyzw(quat))),
                             static=True)
                self.rec.log(entity, _shape_archetype(rr, geom), static=True)
            self._shapes_logged = True
        for body, (pos, quat) in body_poses.items():
            times, positions, quats = self._poses.setdefault(f"world/{body}", ([], [], []))
            times.append(float(t))
            positions.append(pos)
            quats.append(quat)  # w, x, y, z; reordered for rerun at flush, all at once

    def close(self) -> None:
        try:
            self.flush()
            self.rec.flush()
        finally:
            self.rec.disconnect()


def recorded_entities(path: Path) -> set[str]:
    """Entity paths present in an .rrd file (read back with rerun's chunk reader)."""
    from rerun.chunk import RrdReader

    return {chunk.entity_path for chunk in RrdReader(str(path)).stream()}
