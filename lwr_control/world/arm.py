"""The LWR 4+ as a dm_control entity, compiled by MuJoCo from the project's URDF.

MuJoCo reads the URDF directly (the <mujoco><compiler fusestatic="false" .../></mujoco> element in
it keeps the flange, sweeper and tool frames); the compiled model is saved as MJCF and reloaded
with dm_control.mjcf so it can be attached to the arena. This module adds what a URDF cannot
carry: joint-space PD actuators with velocity feed-forward, motor armature, gravity compensation,
and contact filtering so the arm's own links never collide with each other.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from ..robot import JOINT_NAMES, LWR_URDF, check_urdf

# contype/conaffinity bits: the arm collides with the world (bit 0) but not with itself (bit 1)
ARM_CONTYPE, ARM_CONAFFINITY = 2, 1


@dataclass(frozen=True)
class ArmGains:
    """Joint PD gains of tau = kp (q_cmd - q) + kv (v_cmd - v), and reflected rotor inertia."""

    kp: tuple[float, ...] = (4000.0, 4000.0, 2500.0, 2500.0, 1500.0, 600.0, 600.0)
    kv: tuple[float, ...] = (120.0, 120.0, 70.0, 70.0, 40.0, 15.0, 15.0)
    armature: tuple[float, ...] = (0.4, 0.4, 0.2, 0.2, 0.1, 0.05, 0.05)


class Arm:
    """Owns the arm's MJCF fragment; `mjcf_model` is attached to the arena by the world."""

    def __init__(self, urdf: str | Path = LWR_URDF, gains: ArmGains = ArmGains()):
        urdf = check_urdf(urdf)
        try:
            compiled = mujoco.MjModel.from_xml_path(str(urdf))
        except ValueError as exc:
            raise ValueError(f"URDF {urdf} could not be compiled by MuJoCo: {exc}") from None
        with tempfile.TemporaryDirectory() as tmp:
            xml = Path(tmp) / "arm.xml"
            mujoco.mj_saveLastXML(str(xml), compiled)
            self.mjcf_model = mjcf.from_path(str(xml))
        self.mjcf_model.model = "lwr4plus"
        self.joints = [self.mjcf_model.find("joint", name) for name in JOINT_NAMES]
        if any(j is None for j in self.joints):
            raise ValueError(f"URDF {urdf} lacks one of the joints {JOINT_NAMES}")
        for body in self.mjcf_model.worldbody.find_all("body"):
            body.gravcomp = 1.0
        for geom in self.mjcf_model.find_all("geom"):
            if geom.contype is None:  # the collision geoms; visual ones come with contype=0
                geom.contype, geom.conaffinity, geom.group = ARM_CONTYPE, ARM_CONAFFINITY, 3
        for joint, kp, kv, arm in zip(self.joints, gains.kp, gains.kv, gains.armature):
            joint.armature = arm
            joint.damping = 0.0
            self.mjcf_model.actuator.add("position", name=f"{joint.name}_p", joint=joint, kp=kp,
                                         forcerange=joint.actuatorfrcrange, forcelimited=True)
            self.mjcf_model.actuator.add("velocity", name=f"{joint.name}_v", joint=joint, kv=kv,
                                         forcerange=joint.actuatorfrcrange, forcelimited=True)
        self.tool = self.mjcf_model.find("body", "tool")

    @staticmethod
    def command(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The ctrl vector for joint targets q and feed-forward velocities v (actuator order)."""
        return np.column_stack([q, v]).ravel()
