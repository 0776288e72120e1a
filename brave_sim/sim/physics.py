"""The BRAVE arm twin's physics: dm-control `Physics` with named, meaningful readouts.

In the style of `dm_control/suite/cartpole.py`: the model XML sits in assets/mjcf/, this class
adds readouts (`joint_angles()`, `fingertip_contacts()`, `object_height()` ...) so the task,
the back-end and the recorder never index MuJoCo arrays themselves.
"""
from __future__ import annotations

import math
from functools import cached_property

import mujoco
import numpy as np

from dm_control import mujoco as dm_mujoco

from brave_sim.errors import BraveError
from brave_sim.interfaces import FINGERS, JOINTS
from brave_sim.paths import ASSETS
from brave_sim.sim import _dm_compat

_dm_compat.patch_array_sizes()  # before any Physics is built

MJCF_DIR = ASSETS / "mjcf"
OBJECTS: tuple[str, ...] = ("cup", "box")

#: The MuJoCo joint each actuator drives (fingers: the proximal joint the servo horn turns).
DRIVEN_JOINT: dict[str, str] = {
    "base": "base", "elbow": "elbow", "thumb": "thumb_mcp", "index": "index_mcp",
    "middle": "middle_mcp", "ring": "ring_mcp", "little": "little_mcp",
}

#: Hobby-servo classes of each joint and their stall torques (N*m) at 6 V.
SERVO_CLASS: dict[str, str] = {j: ("MG996R" if j in ("base", "elbow") else "SG90") for j in JOINTS}
SERVO_STALL_TORQUE_NM: dict[str, float] = {"MG996R": 0.9, "SG90": 0.18}

#: Rated no-load speeds: MG996R 0.17 s/60 deg, SG90 0.10 s/60 deg. The controller's trajectory
#: limits (ruckig) use these; the model's joint damping makes the same speeds physical limits.
MAX_SPEED_RAD_S: dict[str, float] = {
    j: (math.radians(60) / 0.17 if SERVO_CLASS[j] == "MG996R" else math.radians(60) / 0.10)
    for j in JOINTS
}

_SHAPES = {
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
}


class ArmPhysics(dm_mujoco.Physics):
    """Physics of the arm, the table and one graspable object (body "object")."""

    # ------------------------------------------------------------ cached model indices
    @cached_property
    def _index(self) -> dict:
        m = self.model.ptr
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, DRIVEN_JOINT[j]) for j in JOINTS]
        hand_bodies = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")}
        finger_geoms: dict[int, str] = {}  # colliding geoms (the pads) of each digit
        for finger in FINGERS:
            for part in ("proximal", "distal"):
                body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{finger}_{part}")
                for g in range(m.ngeom):
                    if m.geom_bodyid[g] == body and m.geom_contype[g]:
                        finger_geoms[g] = finger
        obj_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        obj_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == obj_body}
        arm_geoms = {g for g in range(m.ngeom) if m.geom_contype[g] & 2 and m.geom_bodyid[g] != 0}
        obj_jnt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object")
        # the other candidates of a goal-selection scene (scene_cup_choice.xml), in name order
        distractors = sorted((mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b), b) for b in range(m.nbody)
                             if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "").startswith("distractor_"))
        distractor_jnts = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name) for name, _ in distractors]
        return {
            "qpos": np.array([m.jnt_qposadr[j] for j in jid]),
            "qvel": np.array([m.jnt_dofadr[j] for j in jid]),
            "finger_geoms": finger_geoms,
            "hand_bodies": hand_bodies,
            "object_body": obj_body,
            "object_geoms": obj_geoms,
            "arm_geoms": arm_geoms,
            "object_qpos": int(m.jnt_qposadr[obj_jnt]),
            "object_qvel": int(m.jnt_dofadr[obj_jnt]),
            "grip_site": mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "grip_center"),
            "palm_site": mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "palm_bottom"),
            "object_top": mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "object_top"),
            "object_bottom": mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "object_bottom"),
            "table_geom": mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table"),
            "distractor_bodies": [b for _, b in distractors],
            "distractor_qpos": [int(m.jnt_qposadr[j]) for j in distractor_jnts],
            "distractor_qvel": [int(m.jnt_dofadr[j]) for j in distractor_jnts],
        }

    @cached_property
    def object_rest_height(self) -> float:
        """Height of the object's centre when it stands upright on the table (m)."""
        m = self.model.ptr
        return float(-m.site_pos[self._index["object_bottom"]][2])

    @cached_property
    def object_name(self) -> str:
        """Which object this scene holds ("cup" or "box")."""
        m = self.model.ptr
        g = min(self._index["object_geoms"])
        return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)

    # ------------------------------------------------------------ arm
    def joint_angles(self) -> np.ndarray:
        """Actuated joint angles (rad), JOINTS order; fingers: the servo-driven proximal joint."""
        return self.data.ptr.qpos[self._index["qpos"]]

    def joint_velocities(self) -> np.ndarray:
        """Actuated joint velocities (rad/s), JOINTS order."""
        return self.data.ptr.qvel[self._index["qvel"]]

    def actuator_torques(self) -> np.ndarray:
        """Torque each servo applies now (N*m), JOINTS order."""
        return self.data.actuator_force.copy()

    def ctrl_ranges(self) -> np.ndarray:
        """(7, 2) commandable angle range of each actuator (rad)."""
        return self.model.actuator_ctrlrange.copy()

    def force_ranges(self) -> np.ndarray:
        """(7, 2) torque limits of each actuator (N*m): the servo classes' stall torques."""
        return self.model.actuator_forcerange.copy()

    def hand_position(self) -> np.ndarray:
        """World position of the grip centre (between thumb and fingers, under the palm)."""
        return self.data.site_xpos[self._index["grip_site"]].copy()

    def palm_bottom_position(self) -> np.ndarray:
        """World position of the centre of the palm's underside."""
        return self.data.site_xpos[self._index["palm_site"]].copy()

    # ------------------------------------------------------------ object
    def object_position(self) -> np.ndarray:
        """World position of the object's centre (m); the table top is z = 0."""
        return self.data.ptr.xpos[self._index["object_body"]].copy()

    def object_quaternion(self) -> np.ndarray:
        return self.data.xquat[self._index["object_body"]].copy()

    def object_height(self) -> float:
        """How far the object is lifted: centre height minus its upright resting height (m).

        For an upright object this is the height of its bottom above the table top.
        """
        return float(self.data.ptr.xpos[self._index["object_body"], 2] - self.object_rest_height)

    def object_top_height(self) -> float:
        """Height of the top face's centre above the table (m)."""
        return float(self.data.site_xpos[self._index["object_top"]][2])

    def object_tilt(self) -> float:
        """Angle between the object's axis and the vertical (rad)."""
        zz = self.data.ptr.xmat[self._index["object_body"], 8]
        return float(math.acos(min(1.0, max(-1.0, zz))))

    def set_object_pose(self, xy, yaw: float = 0.0) -> None:
        """Stand the object upright at table position `xy`, turned by `yaw` (rad), at rest."""
        a = self._index["object_qpos"]
        self.data.qpos[a:a + 3] = (xy[0], xy[1], self.object_rest_height)
        self.data.qpos[a + 3:a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        v = self._index["object_qvel"]
        self.data.qvel[v:v + 6] = 0.0

    # ------------------------------------------------------------ other candidates
    @property
    def distractor_count(self) -> int:
        """How many other graspable objects the scene holds (0 but in a goal-selection scene)."""
        return len(self._index["distractor_bodies"])

    def distractor_positions(self) -> np.ndarray:
        """(distractor_count, 3) world positions of the other objects' centres (m)."""
        return self.data.ptr.xpos[self._index["distractor_bodies"]].copy()

    def distractor_heights(self) -> np.ndarray:
        """How far each other object is lifted above its upright rest (they match "object")."""
        return self.distractor_positions()[:, 2] - self.object_rest_height

    def set_distractor_pose(self, k: int, xy, yaw: float = 0.0) -> None:
        """Stand distractor k upright at table position `xy`, turned by `yaw`, at rest."""
        a, v = self._index["distractor_qpos"][k], self._index["distractor_qvel"][k]
        self.data.qpos[a:a + 3] = (xy[0], xy[1], self.object_rest_height)
        self.data.qpos[a + 3:a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        self.data.qvel[v:v + 6] = 0.0

    # ------------------------------------------------------------ contacts
    def contact_summary(self) -> dict:
        """One pass over the active contacts: {"fingers": {digit: touching the object},
        "hand": any arm geom touching the object, "table": the object touching the table}.

        The loop, the task verdict and the readouts all ask between two steps; the answer is
        kept until the state (time, contact count, positions) changes."""
        d = self.data.ptr
        key = (d.time, d.ncon, d.qpos.tobytes())
        cached = getattr(self, "_contacts_cache", None)
        if cached is not None and cached[0] == key:
            return {"fingers": dict(cached[1]["fingers"]), "hand": cached[1]["hand"],
                    "table": cached[1]["table"]}
        summary = self._scan_contacts()
        self._contacts_cache = (key, summary)
        return {"fingers": dict(summary["fingers"]), "hand": summary["hand"], "table": summary["table"]}

    def _scan_contacts(self) -> dict:
        idx = self._index
        obj, fingers_of, arm = idx["object_geoms"], idx["finger_geoms"], idx["arm_geoms"]
        table = idx["table_geom"]
        fingers = dict.fromkeys(FINGERS, False)
        hand = on_table = False
        d = self.data.ptr
        if d.ncon:
            for g1, g2 in d.contact.geom[:d.ncon].tolist():
                if g1 in obj:
                    other = g2
                elif g2 in obj:
                    other = g1
                else:
                    continue
                if other == table:
                    on_table = True
                elif other in arm:
                    hand = True
                    finger = fingers_of.get(other)
                    if finger:
                        fingers[finger] = True
        return {"fingers": fingers, "hand": hand, "table": on_table}

    def fingertip_contacts(self) -> dict[str, bool]:
        """For each digit: is any of its phalanges touching the object?"""
        return self.contact_summary()["fingers"]

    def hand_touches_object(self) -> bool:
        """Is any part of the arm (palm, phalanges, forearm) touching the object?"""
        return self.contact_summary()["hand"]

    def object_on_table(self) -> bool:
        return self.contact_summary()["table"]

    @staticmethod
    def is_grasp(fingers: dict[str, bool]) -> bool:
        """Thumb plus at least one opposing finger."""
        return fingers["thumb"] and any(fingers[f] for f in FINGERS[1:])

    def object_grasped(self) -> bool:
        """The thumb and at least one opposing finger touch the object."""
        return self.is_grasp(self.contact_summary()["fingers"])

    # ------------------------------------------------------------ drawing
    def body_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World pose of every named body: name -> (position (3,), quaternion w,x,y,z (4,))."""
        d = self.data.ptr
        xpos, xquat = d.xpos, d.xquat
        return {name: (xpos[b].copy(), xquat[b].copy()) for b, name in self._body_names}

    @cached_property
    def _body_names(self) -> tuple[tuple[int, str], ...]:
        m = self.model.ptr
        return tuple((b, mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)) for b in range(1, m.nbody))

    def geom_shapes(self) -> list[dict]:
        """Visible simple shapes (render groups 0-2), each in its body's frame, for drawing
        the scene elsewhere; the collision-only pads and table plane are left out.

        `size` follows MuJoCo: box half-extents (3); capsule/cylinder (radius, half-length) along
        the local z axis; sphere (radius,). Body "world" holds the static table. The shapes
        never change, so they are built once.
        """
        return [dict(shape) for shape in self._geom_shapes]

    @cached_property
    def _geom_shapes(self) -> list[dict]:
        m = self.model.ptr
        shapes = []
        for g in range(m.ngeom):
            kind = _SHAPES.get(int(m.geom_type[g]))
            mat = int(m.geom_matid[g])
            rgba = (m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g]).astype(float)
            if kind is None or rgba[3] == 0 or m.geom_group[g] > 2:
                continue
            size = m.geom_size[g]
            size = size[:3] if kind == "box" else size[:2] if kind in ("capsule", "cylinder") else size[:1]
            body = int(m.geom_bodyid[g])
            shapes.append({
                "name": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}",
                "body": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body) or "world",
                "type": kind,
                "size": size.astype(float).copy(),
                "pos": m.geom_pos[g].astype(float).copy(),
                "quat": m.geom_quat[g].astype(float).copy(),
                "rgba": rgba.copy(),
            })
        return shapes

    # ------------------------------------------------------------ stepping
    def step_n(self, n: int) -> None:
        """Advance the physics by n timesteps in one call (no per-step Python)."""
        if n > 0:
            mujoco.mj_step(self.model.ptr, self.data.ptr, nstep=int(n))


#: objects a goal-selection scene (several candidates) is built for
CHOICE_OBJECTS: tuple[str, ...] = ("cup",)
#: most candidates a goal-selection scene holds ("object" and three distractors)
MAX_CANDIDATES = 4


def scene_path(object: str = "cup", choice: bool = False):
    """The MJCF file of the grasp scene holding `object` (`choice`: and its distractors)."""
    if object not in OBJECTS:
        raise BraveError(f"unknown object {object!r}: choose one of {', '.join(OBJECTS)}.")
    if choice:
        if object not in CHOICE_OBJECTS:
            raise BraveError(f"task.candidates > 1 needs object = {' or '.join(map(repr, CHOICE_OBJECTS))} "
                             f"(no goal-selection scene holds {object!r}s).")
        return MJCF_DIR / f"scene_{object}_choice.xml"
    return MJCF_DIR / f"scene_{object}.xml"


def load_physics(object: str = "cup", choice: bool = False) -> ArmPhysics:
    """The arm on its stand at the table with `object` ("cup" or "box") in front of it;
    `choice`: with the goal-selection scene's other candidates beside it."""
    return ArmPhysics.from_xml_path(str(scene_path(object, choice)))
