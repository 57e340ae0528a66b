"""The environment's reward, shaped from the trash's distance to the dustpan.

With d_t the distance (m) from the trash's centre to the dustpan's centre (x, y) at the end of
step t (d_0 at reset):

    r_t = (d_{t-1} - d_t) / DISTANCE_SCALE  +  SUCCESS_BONUS * [step t ends the episode with the trash in the pan]

so an episode's shaped part sums to (d_0 - d_T) / DISTANCE_SCALE, about 3 to 5 for a start in the
region swept into the pan, and the bonus makes success outweigh any progress short of it. A
safety stop ends the episode without the bonus.
"""
from __future__ import annotations

import numpy as np

DISTANCE_SCALE = 0.1   # m of progress worth a reward of 1
SUCCESS_BONUS = 10.0


def distance_to_pan(trash_xy, layout) -> float:
    return float(np.hypot(*(np.asarray(trash_xy[:2], dtype=float) - np.array(layout.dustpan_center))))


def reward(d_before: float, d_after: float, ends_in_pan: bool) -> float:
    return (d_before - d_after) / DISTANCE_SCALE + (SUCCESS_BONUS if ends_in_pan else 0.0)
