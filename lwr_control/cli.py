"""`lwr`: the command-line launcher of the sweeping stack."""
from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime
from pathlib import Path

import numpy as np

EPILOG = "Run 'lwr COMMAND --help' for the options of a command."


def _add_trash_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--trash-xy", nargs=2, type=float, metavar=("X", "Y"),
                   help="start position of the trash on the table, metres in the robot's base frame")
    g.add_argument("--trash-rel", nargs=2, type=float, metavar=("A", "B"),
                   help="start position relative to the start region: (0,0) and (1,1) are its corners, "
                        "values outside [0, 1] lie outside it")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lwr", epilog=EPILOG,
        description="Vision-guided DMP sweeping with a simulated KUKA LWR 4+: run episodes, solve IK, benchmark.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run one simulated sweeping episode (video, log, summary)",
                         description="Run one episode in the simulator and write episode.mp4, log.csv and "
                                     "summary.json into --out.")
    run.add_argument("--policy", default="straight", choices=["straight"],
                     help="what shapes the motion: straight = zero forcing, the straight line H -> G")
    run.add_argument("--object", default="marker", help="trash object: marker, sponge, paper_ball, bottle_cap, cardboard")
    _add_trash_options(run)
    run.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    run.add_argument("--out", type=Path, help="output folder (default runs/<timestamp>/)")
    run.add_argument("--config", type=Path, help="TOML file with an [episode] table (see lwr_control/config.py)")
    run.add_argument("--duration", type=float, help="simulated seconds (default 10)")
    run.add_argument("--no-video", action="store_true", help="skip episode.mp4 (faster)")
    run.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    ik = sub.add_parser("ik", help="solve inverse kinematics for one pose",
                        description="Solve IK for a pose given as position and roll/pitch/yaw "
                                    "(R = Rz(yaw) Ry(pitch) Rx(roll)) and print the joint angles and the solver info.")
    ik.add_argument("--urdf", type=Path, help="robot description (default: the project's LWR 4+ with sweeper)")
    ik.add_argument("--frame", default="tool", help="frame to place (default tool)")
    ik.add_argument("--target", nargs=6, type=float, required=True, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"))
    ik.add_argument("--seed-q", nargs="+", type=float, help="joint angles to start from (default: the LWR's "
                                                             "elbow-up seed, or mid-range for other robots)")
    ik.add_argument("--json", action="store_true", help="print one JSON object")

    bench = sub.add_parser("bench", help="measure the latency of the control tick's parts")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def cmd_run(args) -> int:
    from tqdm import tqdm

    from .config import EpisodeConfig
    from .episode import run_default_episode

    config = (EpisodeConfig.from_toml(args.config, duration=args.duration) if args.config
              else EpisodeConfig(**({"duration": args.duration} if args.duration else {})))
    if args.no_video:
        config = EpisodeConfig(**{**config.__dict__, "video": False})
    out = args.out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
    bar = tqdm(total=config.n_ticks, unit="tick", desc="episode", disable=args.json, leave=False,
               mininterval=0.5, file=sys.stderr)

    def progress(k, n):
        if k % 250 == 0 or k == n:
            bar.update(k - bar.n)

    summary = run_default_episode(config, policy=args.policy, object_name=args.object, seed=args.seed,
                                  trash_xy=args.trash_xy, trash_rel=args.trash_rel, out_dir=out, progress=progress)
    bar.close()
    if args.json:
        print(json.dumps(summary))
    else:
        verdict = "trash in the dustpan" if summary["success"] else "trash NOT in the dustpan"
        print(f"{summary['policy']} policy, {summary['object']}: {verdict}; outputs in {out}/")
    return 0


def cmd_ik(args) -> int:
    import pinocchio as pin

    from .ik import IK
    from .robot import LWR_URDF
    from .task import NOMINAL_SEED

    urdf = args.urdf or LWR_URDF
    ik = IK.from_urdf(urdf, args.frame)
    x, y, z, roll, pitch, yaw = args.target
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    if args.seed_q is not None:
        seed = np.array(args.seed_q)
    elif Path(urdf).resolve() == LWR_URDF.resolve():
        seed = NOMINAL_SEED
    else:
        seed = ik.posture
    q, info = ik.solve(T, seed)
    result = {"q": q.tolist(), "info": info.as_dict(), "frame": args.frame, "urdf": str(urdf)}
    if args.json:
        print(json.dumps(result))
    else:
        print("q =", " ".join(f"{v:.6f}" for v in q))
        print(f"converged={info.converged} position_error={info.position_error:.3g} m "
              f"orientation_error={info.orientation_error:.3g} rad iterations={info.iterations}")
    return 0 if info.converged else 1


def cmd_bench(args) -> int:
    from .bench import run_benchmarks

    result = run_benchmarks()
    if args.json:
        print(json.dumps(result))
    else:
        for name, r in result.items():
            print(f"{name:12s} median {r['median_us']:7.1f} us   p99 {r['p99_us']:7.1f} us   (n={r['n']})")
    return 0


COMMANDS = {"run": cmd_run, "ik": cmd_ik, "bench": cmd_bench}


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return COMMANDS[args.command](args)
    except ValueError as exc:  # user-facing mistakes: one clear line, no traceback
        print(f"lwr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lwr {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
