"""IK: the seven joint angles that put the sweeper blade at a planar pose above the table (Pinocchio).

    python examples/ik_solve.py
"""
import numpy as np

from lwr_control.ik import IK, planar_pose, tool_pose
from lwr_control.robot import LWR_URDF
from lwr_control.episode.task import NOMINAL_SEED

ik = IK.from_urdf(LWR_URDF, "tool")
target = tool_pose(0.56, 0.0, -np.pi / 2, 0.006)   # x, y (m), blade yaw (rad), tool height (m)
q, info = ik.solve(target, NOMINAL_SEED)
print("joint angles (rad):", np.round(q, 3))
print(f"converged: {info.converged}, position error {info.position_error * 1000:.3f} mm")
print("forward kinematics back to x, y, yaw:", np.round(planar_pose(ik.forward(q)), 4))
