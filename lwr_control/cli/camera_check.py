"""`lwr camera-check`: is the camera where it was calibrated? (thesis Fig. 3.2; `lwr run` runs it first)"""
from __future__ import annotations

import sys

from .common import _number, add_config_option, add_scene_options, print_json, scenery_from_args, sweep_config

REFUSED = 3   # exit status of a check that fails, and of `lwr run` refusing to move


def add(sub) -> None:
    from ..world.camera_check import MAX_SHIFT_LIMIT, MAX_TURN_LIMIT, CheckLimits

    p = sub.add_parser("camera-check", help="estimate the camera's offset from its calibrated pose; exit 3 if too far",
                       description="Render the live frame with the arm at home, estimate the camera's pose from the "
                                   "base marker and the table's edges, print the offset from the calibrated pose "
                                   "and the features' pixel residuals; exit 0 within the limits, 3 outside them or "
                                   "when the marker is not found.")
    add_scene_options(p, allow_random=False)
    add_config_option(p)
    p.add_argument("--max-shift", type=_number(above=0.0, maximum=MAX_SHIFT_LIMIT), default=CheckLimits.shift_m,
                   metavar="M", help="largest offset across the image (dx, dy) in metres; along the optical axis "
                                     "the focal length's uncertainty is added (see lwr_control/world/camera_check.py)")
    p.add_argument("--max-turn", type=_number(above=0.0, maximum=MAX_TURN_LIMIT), default=CheckLimits.turn_deg,
                   metavar="DEG", help="largest roll, pitch or yaw in degrees")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")


def check(stack, object_name: str, scenery, trash_xy, limits=None) -> dict:
    """The camera check in the stack's world of `object_name` and `scenery`, the trash at trash_xy."""
    from ..world.camera_check import CheckLimits, check_camera

    world = stack.world(object_name, scenery)
    return check_camera(world, stack.q_home, trash_xy, limits or CheckLimits())


def report(result: dict, as_json: bool) -> int:
    """Print the result; the exit status (0 within the limits, REFUSED not)."""
    from ..world.camera_check import describe

    if as_json:
        print_json({k: result[k] for k in ("offset", "residuals_px", "points", "within", "limits", "reason")})
    elif result["offset"] is not None:
        residuals = ", ".join(f"{name} {rms:.2f} px" for name, rms in result["residuals_px"].items())
        print(f"camera offset: {describe(result['offset'])}\nresiduals (RMS): {residuals}")
    if not result["within"]:
        print(result["reason"], file=sys.stderr)
        return REFUSED
    return 0


def run(args) -> int:
    from ..episode import Stack
    from ..world.camera_check import CheckLimits

    config = sweep_config(args.config, video=False)   # the table whose edges it looks for: as lwr run --config's
    limits = CheckLimits(args.max_shift, args.max_turn)
    scenery = scenery_from_args(args, config.scene)
    stack = Stack(config)
    try:
        result = check(stack, "marker", scenery, config.scene.region_point(0.5, 0.5), limits)
    finally:
        stack.close()
    return report(result, args.json)


def refuse_run(out, result: dict, summary: dict, as_json: bool) -> int:
    """`lwr run` on a failed check: no motion, the summary alone in the run's folder; REFUSED."""
    from perception.outputs import write_json

    summary = {**summary, "refused": True, "reason": result["reason"], "camera_check": result}
    write_json(out / "summary.json", summary, indent=2)
    if as_json:
        print_json(summary)
    print(f"lwr run: refused: {result['reason']}", file=sys.stderr)
    return REFUSED
