"""How confident a shipped single-object model is with its object in view and without it, in drawn scenes.

    python docs/robustness/absence_confidence.py OBJECTS [SCENES] [DISTRACTORS]   # e.g. marker 20 0

For each object (comma-separated), SCENES drawn scenes (seeded) with the object at a random point
of the start region and the arm at home: the network's window-mass confidence on the start frame's
crop, rendered with the object and without it (the same scene). The confidence gate
(`filter.min_confidence`, 0.5) can tell "not in view" only where the two lie apart.
"""
import sys

import numpy as np

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.world.scenery import draw_scenery
from perception.preprocess import crop_view


def confidences(stack: Stack, name: str, scenes: int, distractors: int, rng) -> tuple[np.ndarray, np.ndarray]:
    policy = stack.policy("cnn", stack.layout.region_point(0.5, 0.5), name)
    predictor = policy.predictor
    seen, unseen = [], []
    for _ in range(scenes):
        world = stack.world(name, draw_scenery(int(rng.integers(2**31)), stack.layout, distractors=distractors))
        world.reset(stack.q_home, stack.layout.region_point(*rng.uniform(0, 1, 2)))
        for with_trash, out in ((True, seen), (False, unseen)):
            view = crop_view(world.render(with_trash=with_trash, crop=policy.crop), predictor.input_size,
                             predictor.cover)
            out.append(predictor.raw_view(view)[1])
    return np.array(seen), np.array(unseen)


def main(names: list[str], scenes: int, distractors: int) -> None:
    stack = Stack(SweepConfig(video=False))
    rng = np.random.default_rng(123 + distractors)
    for name in names:
        seen, unseen = confidences(stack, name, scenes, distractors, rng)
        print(f"{name:11s} in view: min {seen.min():.3f}, 5th percentile {np.percentile(seen, 5):.3f}, median "
              f"{np.median(seen):.3f} | not in view: median {np.median(unseen):.3f}, 95th percentile "
              f"{np.percentile(unseen, 95):.3f}, max {unseen.max():.3f}", flush=True)
    stack.close()


if __name__ == "__main__":
    if not 2 <= len(sys.argv) <= 4:
        sys.exit(__doc__)
    main(sys.argv[1].split(","), int(sys.argv[2]) if len(sys.argv) > 2 else 20,
         int(sys.argv[3]) if len(sys.argv) > 3 else 0)
