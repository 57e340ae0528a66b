"""The dustpan at the goal: a low three-walled pan whose open side faces the arriving trash.

Walls only, and a visual floor that does not collide, so trash slides in without a lip to climb.
"""
from __future__ import annotations

from dm_control import mjcf

from .layout import Layout


class Dustpan:
    def __init__(self, layout: Layout, name: str = "dustpan"):
        """The pan of `layout` (its dustpan_* fields); `name` tells several pans of one world apart."""
        self.mjcf_model = mjcf.RootElement(model=name)
        (cx, cy), (w, d) = layout.dustpan_center, layout.dustpan_inner
        t, h = layout.dustpan_wall
        # pan frame: x along the way in (dustpan_heading), y across it
        body = self.mjcf_model.worldbody.add("body", name="pan", pos=[cx, cy, 0.0],
                                             euler=[0.0, 0.0, layout.dustpan_heading])
        rgba = [0.15, 0.55, 0.25, 1.0]
        walls = {"back": ([(d + t) / 2, 0.0, h / 2], [t / 2, w / 2 + t, h / 2]),
                 "left": ([0.0, (w + t) / 2, h / 2], [d / 2, t / 2, h / 2]),
                 "right": ([0.0, -(w + t) / 2, h / 2], [d / 2, t / 2, h / 2])}
        for name, (pos, size) in walls.items():
            body.add("geom", name=name, type="box", pos=pos, size=size, rgba=rgba, friction=[0.3, 0.005, 0.0001])
        body.add("geom", name="floor", type="box", pos=[0.0, 0.0, 0.0005], size=[d / 2, w / 2, 0.0005],
                 rgba=[0.25, 0.7, 0.35, 1.0], contype=0, conaffinity=0)
