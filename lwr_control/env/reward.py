"""The environment's reward, shaped from the trash's distance to the dustpan.

With d_t the distance (m) from the trash's centre to the dustpan's centre (x, y) at the end of
step t (d_0 at reset):

    r_t = (d_{t-1} - d_t) / DISTANCE_SCALE  +  SUCCESS_BONUS * [step t ends the episode with the trash in the pan]

so an episode's shaped part sums to (d_0 - d_T) / DISTANCE_SCALE, about 3 to 5 for a start in the
region swept into the pan, and the bonus makes success outweigh any progress short of it. The
bonus goes by where the trash lies when the episode ends, whatever ended it: a safety stop with the
trash already in the pan earns it, one short of the pan does not.
"""
from __future__ import annotations

DISTANCE_SCALE = 0.1   # m of progress worth a reward of 1
SUCCESS_BONUS = 10.0


def reward(d_before: float, d_after: float, ends_in_pan: bool) -> float:
    return (d_before - d_after) / DISTANCE_SCALE + (SUCCESS_BONUS if ends_in_pan else 0.0)
