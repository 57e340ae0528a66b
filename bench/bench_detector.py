"""Per-frame cost of the sort task's object detector beside the one-object network (issue 14: at most 2x).

Run: .venv/bin/python bench/bench_detector.py [--frames N] [--seed S] [--weights W.npz]
Both run on the same random 288x288 crops (the network's square rendered at 3x its 96x96 input), one
thread each, the way the control loop calls them (preprocessing included); prints the median and
99th percentile of each and the ratio of the medians. The images' content does not change the cost.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_perception import per_frame_us  # noqa: E402  (this folder, first on the path of a script run)
from perception import load_model  # noqa: E402
from perception.detection import load_detector  # noqa: E402
from perception.shipped import SHIPPED_DETECTOR  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=500, help="frames timed per network (default 500)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random crops (default 0)")
    parser.add_argument("--weights", type=Path, default=SHIPPED_DETECTOR, help="detector weights (default shipped)")
    args = parser.parse_args()

    one, detector = load_model(), load_detector(args.weights)
    size = 3 * detector.input_size
    crops = np.random.default_rng(args.seed).integers(0, 256, size=(args.frames, size, size, 3), dtype=np.uint8)
    per_frame_us(one.locate_crop, crops[:20])  # warm-up: the traced graphs' first calls
    per_frame_us(detector.detect_crop, crops[:20])
    # alternate the two in rounds, so a load change on the shared machine hits both alike
    rounds = [(per_frame_us(one.locate_crop, part), per_frame_us(detector.detect_crop, part))
              for part in np.array_split(crops, 5)]
    base, det = (np.concatenate(r) for r in zip(*rounds))
    for name, t in (("one-object cnn (baseline)", base), (f"detector, {len(detector.kinds)} kinds", det)):
        print(f"{name:28s} median {np.median(t):8.1f} us   p99 {np.percentile(t, 99):8.1f} us")
    print(f"detector / one-object cnn (medians): {np.median(det) / np.median(base):.2f}x   (target <= 2x)")


if __name__ == "__main__":
    main()
