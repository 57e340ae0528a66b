"""Per-frame cost of two one-object CNNs, each on the crop it is given in closed loop.

Issue 13 lets a network grow where robustness needs it if perception per frame stays within 2x
today's.

Run: .venv/bin/python bench/bench_perception.py [--baseline W.npz] [--candidate W.npz] [--frames N] [--seed S]
Each network sees random crops of the frame's right square rendered at 3x its own input
(world/camera.network_crop), on one thread, the way the control loop calls it (preprocessing, the
conv layers, the windowed soft-argmax and the filter); the two alternate in rounds so that a load
change on this shared machine hits both alike. Prints the median and 99th percentile of each and the
ratio of the medians. The images' content does not change the cost.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lwr_control.world.camera import network_crop  # noqa: E402
from perception import load_model  # noqa: E402
from perception.shipped import SHIPPED_WEIGHTS  # noqa: E402

ROUNDS = 5


def per_frame_us(call, crops) -> np.ndarray:
    out = np.empty(len(crops))
    for i, crop in enumerate(crops):
        start = time.perf_counter_ns()
        call(crop)
        out[i] = time.perf_counter_ns() - start
    return out / 1000.0


def crops_for(predictor, frames: int, seed: int) -> np.ndarray:
    size = network_crop(predictor.input_size).resolution
    return np.random.default_rng(seed).integers(0, 256, size=(frames, size, size, 3), dtype=np.uint8)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--baseline", type=Path, default=SHIPPED_WEIGHTS["marker"], help="weights of the baseline")
    parser.add_argument("--candidate", type=Path, default=SHIPPED_WEIGHTS["real objects"],
                        help="weights compared with it")
    parser.add_argument("--frames", type=int, default=500, help="frames timed per network")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random crops")
    args = parser.parse_args()
    if args.frames < ROUNDS:
        parser.error(f"--frames: at least {ROUNDS}")
    for option, path in (("--baseline", args.baseline), ("--candidate", args.candidate)):
        if not path.is_file():
            parser.error(f"{option}: no weights file {path}")

    nets = [load_model(args.baseline), load_model(args.candidate)]
    crops = [crops_for(net, args.frames, args.seed) for net in nets]
    for net, c in zip(nets, crops):
        per_frame_us(net.locate_crop, c[:20])  # warm-up: the traced graphs' first calls
    rounds = [[per_frame_us(net.locate_crop, part) for net, part in zip(nets, parts)]
              for parts in zip(*(np.array_split(c, ROUNDS) for c in crops))]
    base, cand = (np.concatenate(r) for r in zip(*rounds))
    for name, net, t in (("baseline", nets[0], base), ("candidate", nets[1], cand)):
        size = net.input_size
        print(f"{name:9s} {size}x{size} input   median {np.median(t):8.1f} us   p99 {np.percentile(t, 99):8.1f} us")
    print(f"candidate / baseline (medians): {np.median(cand) / np.median(base):.2f}x   (target <= 2x)")


if __name__ == "__main__":
    main()
