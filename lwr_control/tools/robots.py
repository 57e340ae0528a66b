"""The arms `lwr ik --robot` knows: our LWR 4+ and the fixed-base arms of example-robot-data.

example-robot-data (a dependency) installs its robots' URDFs under its prefix,
share/example-robot-data/robots/; its Python loaders are a package of their own that pins an older
release of the data, so the arms are read here with Pinocchio, kinematics only (no meshes). Each arm
has its tip frame in ARMS: the tool-centre point or tool flange its description names (panda_hand_tcp,
tool0, link_eef, ...) or, where none is named, its flange. Joints that do not move the tip (a gripper's fingers) are locked at their
neutral position, and a continuous joint is read as a revolute one over its URDF limits (+-2 pi
where it gives none), so that every joint has one angle, as the IK needs (nq == nv). The arms with
fewer than six joints (so100, so101) are left out: they cannot reach a general pose.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

from ..robot import LWR_URDF, check_urdf

LWR = "lwr"
LWR_TIP = "tool"
# name (example-robot-data's own) -> (URDF under its robots/ folder, tip frame)
ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "z1": ("z1_description/urdf/z1.urdf", "link06"),  # its flange: the gripper names a joint and a link alike
    "talos_arm": ("talos_data/robots/talos_left_arm.urdf", "wrist_left_ft_tool_link"),
}
ROBOTS = (LWR, *ARMS)
DATA_FOLDER = "cmeel.prefix/share/example-robot-data/robots"  # inside the installed distribution


def robots_folder() -> Path:
    """example-robot-data's robots/ folder, where its installed distribution put it."""
    try:
        folder = Path(metadata.distribution("example-robot-data").locate_file(DATA_FOLDER))
    except metadata.PackageNotFoundError:
        raise ValueError("example-robot-data is not installed; `pip install example-robot-data`") from None
    if not folder.is_dir():
        raise ValueError(f"example-robot-data has no robots folder at {folder}")
    return folder


def _known(name: str) -> str:
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known: {', '.join(ROBOTS)}")
    return name


def robot_urdf(name: str) -> Path:
    """The URDF of a known robot."""
    return LWR_URDF if _known(name) == LWR else check_urdf(robots_folder() / ARMS[name][0])


def tip_frame(name: str) -> str:
    """The frame `lwr ik --robot NAME` places by default."""
    return LWR_TIP if _known(name) == LWR else ARMS[name][1]


def _one_angle_per_joint(path: Path) -> str:
    """The URDF's text with each continuous joint made revolute over its limits (or +-2 pi)."""
    root = ET.parse(path).getroot()
    for joint in root.iter("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="1")
            limit.set("lower", limit.get("lower", str(-2 * math.pi)))
            limit.set("upper", limit.get("upper", str(2 * math.pi)))
    return ET.tostring(root, encoding="unicode")


def load_arm(name: str, frame: str | None = None):
    """The Pinocchio model of a known robot, reduced to the joints that move `frame` (default: its
    tip frame)."""
    import pinocchio as pin

    path = robot_urdf(name)
    try:
        model = pin.buildModelFromXML(_one_angle_per_joint(path))
    except (RuntimeError, ValueError) as exc:
        raise ValueError(f"URDF {path} could not be loaded by Pinocchio: {exc}") from None
    frame = frame or tip_frame(name)
    if not model.existFrame(frame):
        raise ValueError(f"frame {frame!r} is not in {name}'s model ({path})")
    moving = set(model.supports[model.frames[model.getFrameId(frame)].parentJoint])
    locked = [j for j in range(1, model.njoints) if j not in moving]
    return pin.buildReducedModel(model, locked, pin.neutral(model)) if locked else model
