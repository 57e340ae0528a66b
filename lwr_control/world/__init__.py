"""The simulated sweeping world: table, arm, dustpan, trash and camera, composed with dm_control.mjcf."""
from .layout import Layout
from .sim import SweepWorld

__all__ = ["Layout", "SweepWorld"]
