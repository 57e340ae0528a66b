"""Which camera frame the loop gets at a camera tick: the one taken now, or (pipelined) the last one.

Pipelined, the frame taken at one camera tick is read at the next: the software renderer
rasterizes it in its own threads while the loop steps the arm (world/frames.py), and perception
sees it one frame period late, as it would a camera's readout. A frame is taken after the
perception of the previous one, so the rasterizer and the network never run at the same time.
The first frame is waited for, so perception answers before the arm moves; the next camera tick
only takes a frame, and from then on every camera tick reads one and takes one.

A camera tick takes the 640x480 frame (for a recorder or a policy that looks at it), the crop a
policy perceives (world/camera.py's Crop), or both at once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.camera import Crop


@dataclass(frozen=True)
class Frame:
    image: np.ndarray | None   # the 640x480 frame (None: not taken)
    t: float                   # when it was taken, s
    trash: np.ndarray          # the trash's true position then (world xyz)
    crop: np.ndarray | None = None   # the crop rendered on its own (None: not taken)


class FramePipeline:
    def __init__(self, world, pipelined: bool = True, frame: bool = True, crop: Crop | None = None):
        """`frame`: take the 640x480 frame; `crop`: take this crop of it (camera.py)."""
        self.world, self.pipelined, self.frame, self.crop = world, pipelined, frame, crop
        self._pending: tuple[float, np.ndarray] | None = None   # taken, being rendered
        self._due: tuple[float, np.ndarray] | None = None       # to take once perception is done
        self._started = False

    def shoot(self, t: float, trash: np.ndarray) -> Frame | None:
        """The frame to perceive at the camera tick of instant t (None: none is ready). Pipelined, the
        frame of instant t is taken by `take_next`, once perception has run."""
        if not (self.pipelined and self._started):
            self._started = True
            return self.still(t, trash)
        self._due = (t, trash)
        return self.flush()

    def take_next(self) -> None:
        """Start rendering the frame due, after the perception: the rasterizer never runs beside the
        network (oneDNN's convolution crashed, 1 in 6 to 26 episodes, when it did)."""
        if self._due is not None:
            self.world.capture(frame=self.frame, crop=self.crop)
            self._pending, self._due = self._due, None

    def flush(self) -> Frame | None:
        """The frame still being rendered, if any (at the end of an episode)."""
        if self._pending is None:
            return None
        (t, trash), self._pending = self._pending, None
        return _frame(self.world.collect(), t, trash)

    def still(self, t: float, trash: np.ndarray) -> Frame:
        """A frame of the scene as it is, taken and read now (outside the pipeline)."""
        self.world.capture(frame=self.frame, crop=self.crop)
        return _frame(self.world.collect(), t, trash)


def _frame(shot, t: float, trash: np.ndarray) -> Frame:
    return Frame(shot.frame, t, trash, shot.crop)
