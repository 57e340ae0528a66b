"""Dynamic movement primitives for the planar sweep (x, y, yaw), numpy and scikit-learn only.

    DMP                   eq. (1.1) transformation systems: reset / step / fit_demo / rollout
    TaskParameterizedGMR  the teacher F(s, T) after Pervez & Lee 2017: fit / predict / save / load
    interpolate_forcing   a fitted forcing table (s, F) as a callable for rollout
    wrap                  angles to (-pi, pi]
"""

from .angles import wrap
from .forcing import interpolate_forcing
from .primitive import DMP
from .teacher import TaskParameterizedGMR

__all__ = ["DMP", "TaskParameterizedGMR", "interpolate_forcing", "wrap"]
