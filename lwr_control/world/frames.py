"""Camera frames in two halves: `capture` the scene now, `collect` its pixels later.

Mesa's software renderer rasterizes in its own threads once the commands are flushed; reading the
pixels is what waits for it. Captured at a camera tick and collected a few physics steps later,
a frame costs the control thread little more than the scene update and the copy (measured here:
a 640x480 read waits 9 ms right after the draw, 0.6 ms after 5 ms of other work).
"""
from __future__ import annotations

import mujoco
import numpy as np


class FrameRenderer:
    """Offscreen RGB frames of one model's camera: `capture` a frame, then `collect` its pixels."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int):
        from OpenGL import GL  # after lwr_control set PYOPENGL_PLATFORM to the GL backend

        self._flush = GL.glFlush
        self._context = mujoco.GLContext(width, height)
        self._context.make_current()
        self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        self._model = model
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._buffer = np.empty((height, width, 3), dtype=np.uint8)
        self.pending = False

    def capture(self, data: mujoco.MjData, camera_id: int) -> None:
        """Draw the scene of `data` as it is now and start the rasterization; returns at once."""
        self._context.make_current()
        self._camera.fixedcamid = camera_id
        mujoco.mjv_updateScene(self._model, data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._mjr)
        self._flush()
        self.pending = True

    def collect(self) -> np.ndarray:
        """The last captured frame, HxWx3 uint8 RGB, top row first (waits for the rasterization)."""
        if not self.pending:
            raise RuntimeError("FrameRenderer.collect: no frame captured since the last collect")
        self._context.make_current()
        mujoco.mjr_readPixels(self._buffer, None, self._rect, self._mjr)
        self.pending = False
        return np.flipud(self._buffer).copy()

    def close(self) -> None:
        if self._context is not None:
            self._context.make_current()  # the GL objects belong to this context, not the current one
            self._mjr.free()
            self._context.free()
            self._context = None
