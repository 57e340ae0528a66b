"""`lwr replay`: a recorded joint path through the gate into the arm."""
from __future__ import annotations

from pathlib import Path

from .common import object_name, print_json


def add(sub) -> None:
    rp = sub.add_parser("replay", help="replay a recorded joint path through the safety gate into the simulator",
                        description="Replay DIR/<motion> (data.txt) or a run's log.csv: the joint path is "
                                    "interpolated to 500 Hz, passed through the safety gate into the simulated arm, "
                                    "and the tracking error is reported.")
    rp.add_argument("recording", type=Path, help="a motion folder or a log.csv")
    rp.add_argument("--object", type=object_name, default="marker", help="trash object placed where the recording had it")
    rp.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from ..episode import Stack
    from ..tools.replay import replay

    stack = Stack()
    try:
        report = replay(stack, args.recording, object_name=args.object)
    finally:
        stack.close()
    if args.json:
        print_json(report)
    else:
        j, c = report["joint_error_rad"], report["tool_error_m"]
        print(f"replayed {report['duration_s']:.2f} s: joint error max {j['max']:.4f} rad (rms {j['rms']:.4f}), "
              f"tool error max {1000 * c['max']:.1f} mm (rms {1000 * c['rms']:.1f}); "
              f"stop: {report['stop_reason'] or 'none'}")
    return 0
