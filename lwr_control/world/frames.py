"""Camera frames in two halves: `capture` the scene now, `collect` its pixels later.

Mesa's software renderer rasterizes in its own threads once the commands are flushed; reading the
pixels is what waits for it. Captured at a camera tick and collected a few physics steps later,
a frame costs the control thread little more than the scene update and the copy (measured here:
a 640x480 read waits 9 ms right after the draw, 0.6 ms after 5 ms of other work).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class Shot:
    """What one capture took: the camera frame and a crop of it rendered on its own, each None if not asked for."""
    frame: np.ndarray | None
    crop: np.ndarray | None


class FrameRenderer:
    """Offscreen RGB frames of one model's cameras: `capture` one or several views side by side in
    the offscreen buffer (width x height, at most), then `collect` their pixels."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int):
        from OpenGL import GL  # after lwr_control set PYOPENGL_PLATFORM to the GL backend

        self._flush = GL.glFlush
        self._context = mujoco.GLContext(width, height)
        self._context.make_current()
        self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        self._model, self._width, self._height = model, width, height
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._buffers: dict[tuple[int, int], np.ndarray] = {}
        self._pending: list[tuple[mujoco.MjrRect, np.ndarray]] = []

    def capture(self, data: mujoco.MjData, views) -> None:
        """Draw the scene of `data` as it is now through each view, (camera id, height, width, left:
        its first column in the buffer), and start the rasterization; returns at once."""
        self._context.make_current()
        self._pending = []
        for camera_id, height, width, left in views:
            if left + width > self._width or height > self._height:
                raise ValueError(f"FrameRenderer: a {width}x{height} view at column {left} does not fit its "
                                 f"{self._width}x{self._height} buffer")
            rect = mujoco.MjrRect(left, 0, width, height)
            self._camera.fixedcamid = camera_id
            mujoco.mjv_updateScene(self._model, data, self._option, None, self._camera,
                                   mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
            mujoco.mjr_render(rect, self._scene, self._mjr)
            buffer = self._buffers.setdefault((height, width), np.empty((height, width, 3), dtype=np.uint8))
            self._pending.append((rect, buffer))
        self._flush()

    def collect(self) -> list[np.ndarray]:
        """The views of the last capture, each HxWx3 uint8 RGB, top row first (waits for the rasterization)."""
        if not self._pending:
            raise RuntimeError("FrameRenderer.collect: no frame captured since the last collect")
        self._context.make_current()
        images = []
        for rect, buffer in self._pending:
            mujoco.mjr_readPixels(buffer, None, rect, self._mjr)
            images.append(np.flipud(buffer).copy())
        self._pending = []
        return images

    def close(self) -> None:
        if self._context is not None:
            self._context.make_current()  # the GL objects belong to this context, not the current one
            self._mjr.free()
            self._context.free()
            self._context = None
