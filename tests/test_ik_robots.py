"""`lwr ik --robot`: the arms of example-robot-data beside our LWR, each solving a pose it can reach."""
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from lwr_control.ik import IK
from lwr_control.tools.robots import ARMS, ROBOTS, load_arm, tip_frame


def lwr(*args):
    return subprocess.run([sys.executable, "-m", "lwr_control", *args], capture_output=True, text=True, timeout=120)


def reachable_pose(name: str) -> tuple[IK, np.ndarray]:
    """The arm's IK and the pose of its tip at a configuration away from its mid-range posture."""
    ik = IK(load_arm(name), tip_frame(name))
    return ik, ik.forward(np.clip(ik.posture + 0.3, ik.q_min, ik.q_max))


def test_list_robots_names_every_arm_with_its_joints_and_tip():
    r = lwr("ik", "--list-robots", "--json")
    assert r.returncode == 0, r.stderr
    rows = {row["robot"]: row for row in json.loads(r.stdout)["robots"]}
    assert tuple(rows) == ROBOTS and {"panda", "ur5", "kinova", "xarm7", "z1"} <= set(rows)
    assert rows["lwr"]["joints"] == 7 and rows["lwr"]["tip_frame"] == "tool"
    assert rows["panda"]["joints"] == 7 and rows["panda"]["urdf"].endswith("panda.urdf")  # the fingers locked
    assert all(row["joints"] >= 6 for row in rows.values())


def test_lwr_ik_solves_a_reachable_pose_of_the_panda():
    ik, T = reachable_pose("panda")
    x, y, z = T[:3, 3]
    roll, pitch, yaw = pin.rpy.matrixToRpy(T[:3, :3])
    r = lwr("ik", "--robot", "panda", "--target", *(repr(float(v)) for v in (x, y, z, roll, pitch, yaw)), "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    out = json.loads(r.stdout)
    assert out["info"]["converged"] and out["robot"] == "panda" and out["frame"] == "panda_hand_tcp"
    np.testing.assert_allclose(ik.forward(out["q"]), T, atol=1e-4)


@pytest.mark.parametrize("name", ARMS)
def test_every_arm_reaches_a_pose_of_its_own(name):
    ik, T = reachable_pose(name)
    q, info = ik.solve(T, ik.posture)
    assert info.converged, (name, info)
    np.testing.assert_allclose(ik.forward(q), T, atol=1e-4)


def test_a_continuous_joint_is_read_as_one_angle():
    kinova = load_arm("kinova")
    assert kinova.nq == kinova.nv == 6
    np.testing.assert_allclose([kinova.lowerPositionLimit[0], kinova.upperPositionLimit[0]], [-2 * np.pi, 2 * np.pi])


def test_an_unknown_robot_gets_one_line_naming_the_known_ones():
    r = lwr("ik", "--robot", "r2d2", "--target", "0", "0", "0", "0", "0", "0")
    assert r.returncode == 2 and r.stdout == ""
    error = r.stderr.strip().splitlines()[-1]
    assert error.startswith("lwr ik: error: argument --robot") and "'r2d2'" in error
    assert all(name in error for name in ROBOTS)
