"""Dynamic movement primitives for the planar sweep (x, y, yaw), numpy and scikit-learn only.

    DMP                   eq. (1.1) transformation systems: reset / step / fit_demo / rollout
    PhaseStop             the clock slowed to a halt while the input is missing, and restarted
    TaskParameterizedGMR  the teacher F(s, T) after Pervez & Lee 2017: fit / predict / save / load
    interpolate_forcing   a fitted forcing table (s, F) as a callable for rollout
    wrap                  angles to (-pi, pi]
"""

from .angles import wrap
from .forcing import interpolate_forcing
from .phase_stop import PhaseStop
from .primitive import DMP
from .teacher import TaskParameterizedGMR

__all__ = ["DMP", "PhaseStop", "TaskParameterizedGMR", "interpolate_forcing", "wrap"]
