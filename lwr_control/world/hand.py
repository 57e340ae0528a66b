"""A person's hand and forearm: a kinematic (mocap) body that pushes the trash through contact.

The hand's frame: origin at the bottom centre of its contact block (the palm with the fingers
together), x from the fingertips towards the wrist, z up; the forearm rises from the wrist towards
the elbow. Only the contact block collides, and only with the trash (its contype/conaffinity bits
below); the thumb and the forearm are seen, never felt.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control import mjcf

from .arm import ARM_CONTYPE

# MuJoCo collides geoms a, b when (contype_a & conaffinity_b) or (contype_b & conaffinity_a): the
# hand's bit 2 is in no other geom's conaffinity but the trash's (`touches` adds it there), and
# its conaffinity is empty, so it meets the trash and nothing else
HAND_CONTYPE, HAND_CONAFFINITY = 4, 0
BLOCK_HALF = (0.07, 0.045, 0.014)    # m: the palm and fingers' contact block, half length, width, thickness
FOREARM_RADIUS = 0.032
FOREARM_LENGTH = 0.26                # wrist to elbow
FOREARM_RISE = 0.5                   # rad above the table: it clears the trash the hand pulls
SKIN = (0.87, 0.67, 0.55, 1.0)       # a light skin tone, matte
SLEEVE = (0.2, 0.3, 0.55, 1.0)       # the forearm's sleeve beyond mid-forearm
# m: under the table top, which hides it from the camera, away from the trash; and inside the
# world's bounding box, so the model's extent (which sets the renderer's clip planes) and with it
# every frame stays as it was before the hand
PARK = (0.3, 0.0, -0.35)


class Hand:
    """Owns the hand's MJCF fragment; the world attaches it and makes its frame a mocap body."""

    def __init__(self):
        self.mjcf_model = mjcf.RootElement(model="hand")
        hx, hy, hz = BLOCK_HALF
        body = self.mjcf_model.worldbody
        self.block = body.add("geom", name="block", type="box", pos=[0.0, 0.0, hz], size=[hx, hy, hz],
                              rgba=SKIN, contype=HAND_CONTYPE, conaffinity=HAND_CONAFFINITY,
                              friction=[0.8, 0.005, 0.0001], solref=[0.005, 1.0])
        seen = {"contype": 0, "conaffinity": 0}
        body.add("geom", name="thumb", type="capsule", fromto=[0.03, hy, hz, -0.02, hy + 0.025, hz],
                 size=[0.011], rgba=SKIN, **seen)
        wrist = (hx, 0.0, 2 * hz)
        c, s = math.cos(FOREARM_RISE), math.sin(FOREARM_RISE)
        mid = (wrist[0] + 0.5 * FOREARM_LENGTH * c, 0.0, wrist[2] + 0.5 * FOREARM_LENGTH * s)
        elbow = (wrist[0] + FOREARM_LENGTH * c, 0.0, wrist[2] + FOREARM_LENGTH * s)
        body.add("geom", name="forearm", type="capsule", fromto=[*wrist, *mid], size=[FOREARM_RADIUS * 0.85],
                 rgba=SKIN, **seen)
        body.add("geom", name="sleeve", type="capsule", fromto=[*mid, *elbow], size=[FOREARM_RADIUS],
                 rgba=SLEEVE, **seen)

    @staticmethod
    def touches(body) -> None:
        """Let the hand's block collide with the geoms of `body` (the trash): their conaffinity gains
        the hand's bit, which changes no contact among the other geoms."""
        for geom in body.find_all("geom"):
            geom.conaffinity = (1 if geom.conaffinity is None else geom.conaffinity) | HAND_CONTYPE

    # --- in the compiled world ---------------------------------------------------------------
    def attach_to(self, root: mjcf.RootElement, trash_body) -> None:
        """Attach the hand to the arena as a mocap body at PARK, touching only `trash_body`'s geoms."""
        self.touches(trash_body)
        frame = root.attach(self.mjcf_model)
        frame.mocap, frame.pos = True, PARK

    def bind(self, physics, arm) -> None:
        """Find the hand's mocap slot and geoms, and the arm's collision geoms, in the compiled world."""
        self._model, self._data = physics.model.ptr, physics.data.ptr
        body = self._model.geom_bodyid[int(physics.bind(self.block).element_id)]
        self._mocap = int(self._model.body_mocapid[body])
        self.geoms = np.flatnonzero(self._model.geom_bodyid == body)
        self._arm_geoms = np.array([int(physics.bind(g).element_id) for g in arm.mjcf_model.find_all("geom")
                                    if g.contype == ARM_CONTYPE])
        self._local = [(self._model.geom_pos[g].copy(), _quat_mat(self._model.geom_quat[g])) for g in self.geoms]

    def set_pose(self, position, yaw: float) -> None:
        """Put the hand's frame at `position` (world xyz), its x axis at heading `yaw`: the mocap
        target the next physics step moves it to, and the geoms' poses now (for the camera and
        `arm_distance` before that step)."""
        p = np.asarray(position, dtype=float)
        quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        self._data.mocap_pos[self._mocap], self._data.mocap_quat[self._mocap] = p, quat
        R = _quat_mat(quat)
        for g, (pos, mat) in zip(self.geoms, self._local):
            self._data.geom_xpos[g] = p + R @ pos
            self._data.geom_xmat[g] = (R @ mat).ravel()

    def park(self) -> None:
        """At PARK: out of the camera's view and out of reach of the trash."""
        self.set_pose(PARK, 0.0)

    @property
    def parked(self) -> bool:
        """Whether the hand is at PARK (where `park` puts it), out of the camera's view."""
        return bool(np.array_equal(self._data.mocap_pos[self._mocap], PARK))

    @property
    def pose(self) -> tuple[np.ndarray, float]:
        q = self._data.mocap_quat[self._mocap]
        return self._data.mocap_pos[self._mocap].copy(), float(2 * np.arctan2(q[3], q[0]))

    def arm_distance(self, distmax: float, nearest: np.ndarray | None = None) -> float:
        """The smallest distance (m) between any of the hand's geoms, as posed now, and the arm's
        collision geoms, as the last physics step left them; distmax where all are farther.
        `nearest` (6,), if given, receives the closest points, the hand's then the arm's."""
        m, data = self._model, self._data
        gap = (np.linalg.norm(data.geom_xpos[self.geoms][:, None] - data.geom_xpos[self._arm_geoms][None], axis=2)
               - m.geom_rbound[self.geoms][:, None] - m.geom_rbound[self._arm_geoms][None])
        d, fromto = distmax, np.zeros(6)
        for i, j in zip(*np.nonzero(gap < distmax)):  # bounding spheres farther apart cannot be nearer
            dij = mujoco.mj_geomDistance(m, data, int(self.geoms[i]), int(self._arm_geoms[j]), d, fromto)
            if dij < d:
                d = dij
                if nearest is not None:
                    nearest[:] = fromto
        return float(d)


def _quat_mat(quat) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)
