"""`lwr ik`: inverse kinematics of one pose, for our LWR 4+ or an arm of example-robot-data."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..tools.robots import LWR, ROBOTS
from .common import finite_float, print_json


def add(sub) -> None:
    ik = sub.add_parser("ik", help="solve inverse kinematics for one pose",
                        description="Solve IK for a pose given as position and roll/pitch/yaw "
                                    "(R = Rz(yaw) Ry(pitch) Rx(roll)) and print the joint angles and the solver info. "
                                    "The robot is our LWR 4+ with sweeper, an arm of example-robot-data (--robot) "
                                    "or any URDF (--urdf).")
    robot = ik.add_mutually_exclusive_group()
    robot.add_argument("--robot", default=LWR, choices=ROBOTS, metavar="NAME",
                       help=f"a known robot: {', '.join(ROBOTS)} (default: {LWR}); see --list-robots")
    robot.add_argument("--urdf", type=Path, help="robot description of another arm (then --frame names its tip)")
    robot.add_argument("--list-robots", action="store_true",
                       help="list the known robots (joints, tip frame, URDF) and exit")
    ik.add_argument("--frame", help="frame to place (default: the robot's tip frame, 'tool' for the LWR and --urdf)")
    ik.add_argument("--target", nargs=6, type=finite_float, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
                    help="the pose to reach, in the robot's base frame (m, rad); required unless --list-robots")
    ik.add_argument("--seed-q", nargs="+", type=finite_float, help="joint angles to start from (default: the LWR's "
                                                             "elbow-up seed, or mid-range for other robots)")
    ik.add_argument("--json", action="store_true", help="print one JSON object")


def _list_robots(as_json: bool) -> int:
    from ..tools.robots import load_arm, robot_urdf, tip_frame

    rows = [{"robot": name, "joints": load_arm(name).nq, "tip_frame": tip_frame(name), "urdf": str(robot_urdf(name))}
            for name in ROBOTS]
    if as_json:
        print_json({"robots": rows})
    else:
        for row in rows:
            print(f"{row['robot']:10s} {row['joints']} joints  tip {row['tip_frame']:24s} {row['urdf']}")
    return 0


def _solver(args):
    """(IK, seed, description) for the robot the options name."""
    from ..episode.task import NOMINAL_SEED
    from ..ik import IK
    from ..robot import LWR_URDF
    from ..tools.robots import load_arm, robot_urdf, tip_frame

    if args.urdf is not None:
        ik = IK.from_urdf(args.urdf, args.frame or "tool")
        return ik, NOMINAL_SEED if args.urdf.resolve() == LWR_URDF.resolve() else ik.posture, str(args.urdf)
    if args.robot == LWR:
        ik = IK.from_urdf(LWR_URDF, args.frame or tip_frame(LWR))
        return ik, NOMINAL_SEED, str(LWR_URDF)
    frame = args.frame or tip_frame(args.robot)
    ik = IK(load_arm(args.robot, frame), frame)
    return ik, ik.posture, str(robot_urdf(args.robot))


def run(args) -> int:
    import pinocchio as pin

    if args.list_robots:
        given = [o for o, v in (("--target", args.target), ("--seed-q", args.seed_q)) if v is not None]
        if given:   # a pose to solve for would be dropped unread
            raise ValueError(f"--list-robots lists the robots only; it takes no {' or '.join(given)}")
        return _list_robots(args.json)
    if args.target is None:
        raise ValueError("--target X Y Z ROLL PITCH YAW is required (or --list-robots)")
    ik, seed, urdf = _solver(args)
    x, y, z, roll, pitch, yaw = args.target
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    if args.seed_q is not None:
        if len(args.seed_q) != ik.nq:
            raise ValueError(f"--seed-q: {len(args.seed_q)} joint angles given, the robot has {ik.nq} joints")
        seed = np.array(args.seed_q)
        outside = np.flatnonzero(ik.beyond_limits(seed))
        if len(outside):   # the IK starts from the limits' nearest point, not from the angle given
            j = outside[0]
            raise ValueError(f"--seed-q: joint {j + 1} at {seed[j]:g} rad lies outside its limits "
                             f"[{ik.q_min[j]:g}, {ik.q_max[j]:g}]")
    q, info = ik.solve(T, seed)
    robot = None if args.urdf is not None else args.robot
    result = {"q": q.tolist(), "info": info.as_dict(), "robot": robot, "frame": ik.frame, "urdf": urdf}
    if args.json:
        print_json(result)
    else:
        print("q =", " ".join(f"{v:.6f}" for v in q))
        print(f"converged={info.converged} position_error={info.position_error:.3g} m "
              f"orientation_error={info.orientation_error:.3g} rad iterations={info.iterations}")
    return 0 if info.converged else 1
