"""`lwr perceive`: one rendered frame, the true and the predicted trash position."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .common import (add_config_option, add_scene_options, add_trash_options, check_trash_start, object_name,
                     print_json, scenery_from_args, seed_int, sweep_config)


def add(sub) -> None:
    pc = sub.add_parser("perceive", help="render one camera frame and locate the trash in it with the CNN",
                        description="Place the trash, render one frame in the simulator and print the true and the "
                                    "predicted position (pixels of a 200x200 frame, u horizontal) and the confidence.")
    pc.add_argument("--object", type=object_name, default="marker", help="trash object (default marker)")
    add_trash_options(pc)
    add_scene_options(pc, allow_random=False)
    pc.add_argument("--seed", type=seed_int, default=0, help="seed of the start when no position is given")
    pc.add_argument("--weights", type=Path, help="weights file (default: the shipped model for the object)")
    add_config_option(pc)   # its [scene]: the table, H, region and pan the frame shows
    pc.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from perception import load_model, to_normalized
    from perception.inference import to_px200

    from ..episode import Stack
    from ..episode.task import trash_start

    stack = Stack(sweep_config(args.config, video=False))
    start = trash_start(stack.layout, np.random.default_rng(args.seed), trash_xy=args.trash_xy,
                        trash_rel=args.trash_rel)
    check_trash_start(args, stack.layout, start, args.object)
    scenery = scenery_from_args(args, stack.layout)
    model = load_model(args.weights, object_name=args.object)
    try:
        world = stack.world(args.object, scenery)
        world.reset(stack.q_home, start)
        frame = world.render()
        true_px = to_px200(to_normalized(world.project(world.trash_position())))
    finally:
        stack.close()
    out = model.predict(frame, 1.0)
    result = {"trash_xy": start.tolist(), "true_px": true_px.tolist(), "pred_px": out.uv_px.tolist(), "confidence": out.confidence,
              "scenery": scenery.as_dict()}
    if args.json:
        print_json(result)
    else:
        err = np.abs(out.uv_px - true_px)
        print(f"{args.object} at {start[0]:.3f}, {start[1]:.3f} m: true ({true_px[0]:.1f}, {true_px[1]:.1f}) px, "
              f"predicted ({out.uv_px[0]:.1f}, {out.uv_px[1]:.1f}) px (error {err[0]:.2f} / {err[1]:.2f} px of a "
              f"200x200 frame), confidence {out.confidence:.3f}")
    return 0
