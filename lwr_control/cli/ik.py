"""`lwr ik`: inverse kinematics of one pose."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .common import finite_float, print_json


def add(sub) -> None:
    ik = sub.add_parser("ik", help="solve inverse kinematics for one pose",
                        description="Solve IK for a pose given as position and roll/pitch/yaw "
                                    "(R = Rz(yaw) Ry(pitch) Rx(roll)) and print the joint angles and the solver info.")
    ik.add_argument("--urdf", type=Path, help="robot description (default: the project's LWR 4+ with sweeper)")
    ik.add_argument("--frame", default="tool", help="frame to place (default tool)")
    ik.add_argument("--target", nargs=6, type=finite_float, required=True,
                    metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"))
    ik.add_argument("--seed-q", nargs="+", type=finite_float, help="joint angles to start from (default: the LWR's "
                                                             "elbow-up seed, or mid-range for other robots)")
    ik.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    import pinocchio as pin

    from ..ik import IK
    from ..robot import LWR_URDF
    from ..episode.task import NOMINAL_SEED

    urdf = args.urdf or LWR_URDF
    ik = IK.from_urdf(urdf, args.frame)
    x, y, z, roll, pitch, yaw = args.target
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    if args.seed_q is not None:
        if len(args.seed_q) != ik.nq:
            raise ValueError(f"--seed-q: {len(args.seed_q)} joint angles given, the robot has {ik.nq} joints")
        seed = np.array(args.seed_q)
    elif Path(urdf).resolve() == LWR_URDF.resolve():
        seed = NOMINAL_SEED
    else:
        seed = ik.posture
    q, info = ik.solve(T, seed)
    result = {"q": q.tolist(), "info": info.as_dict(), "frame": args.frame, "urdf": str(urdf)}
    if args.json:
        print_json(result)
    else:
        print("q =", " ".join(f"{v:.6f}" for v in q))
        print(f"converged={info.converged} position_error={info.position_error:.3g} m "
              f"orientation_error={info.orientation_error:.3g} rad iterations={info.iterations}")
    return 0 if info.converged else 1
