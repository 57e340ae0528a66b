"""What a real camera does to a frame after the optics: slight blur, white balance, sensor noise, JPEG.

Pure functions on an HxWx3 uint8 RGB frame. `expose` runs them in a camera's order (lens blur,
sensor noise, the white balance of the image processor, then the compression of the stream) and
returns what `develop` needs to run them again on the same frame (a compact dataset stores the
rendered frames and develops them when read: perception/effects_track.py); `Effects()` changes
nothing.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Effects:
    noise: float = 0.0                       # Gaussian sensor noise, sigma in grey levels (of 255)
    blur: float = 0.0                        # Gaussian blur, sigma in pixels
    jpeg_quality: int | None = None          # a JPEG round trip at this quality; None: none
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)   # gains on R, G, B

    def __post_init__(self):
        object.__setattr__(self, "white_balance", tuple(float(g) for g in self.white_balance))
        if not (0 <= self.noise <= 64 and 0 <= self.blur <= 5):
            raise ValueError(f"image effects: noise must lie in [0, 64] and blur in [0, 5], got {self.noise}, {self.blur}")
        if self.jpeg_quality is not None and not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"image effects: JPEG quality must lie in 1..100, got {self.jpeg_quality}")
        if len(self.white_balance) != 3 or not all(0.5 <= g <= 2.0 for g in self.white_balance):
            raise ValueError(f"image effects: white balance must be three gains in [0.5, 2], got {self.white_balance}")

    def scaled(self, k: float) -> "Effects":
        """The effects on an image of the same view at k times the pixels per unit length: the blur's
        sigma scales with the pixels; so does the noise's, so that both images, resized to one size
        (by averaging), carry noise of one sigma."""
        return Effects(self.noise * k, self.blur * k, self.jpeg_quality, self.white_balance)

    @property
    def identity(self) -> bool:
        return self == Effects()


def blur(frame: np.ndarray, sigma: float) -> np.ndarray:
    return cv2.GaussianBlur(frame, (0, 0), sigmaX=sigma) if sigma > 0 else frame


def white_balance(frame: np.ndarray, gains) -> np.ndarray:
    if tuple(gains) == (1.0, 1.0, 1.0):
        return frame
    levels = np.arange(256, dtype=np.float32)[:, None] * np.asarray(gains, dtype=np.float32)
    table = np.clip(np.rint(levels), 0, 255).astype(np.uint8).reshape(256, 1, 3)
    return cv2.LUT(frame, table)  # a table per channel: ~20x faster than the product on the frame


def add_noise(frame: np.ndarray, sigma: float, pool: np.ndarray, start: int) -> np.ndarray:
    """Gaussian noise of `sigma` grey levels: the window of `pool` (unit normal values, float32) at
    `start`, not values drawn afresh: a 640x480 frame's draw took 55 ms here, a window 1 ms."""
    if sigma <= 0:
        return frame
    noise = pool[start:start + frame.size].reshape(frame.shape)
    return cv2.add(frame, noise * np.float32(sigma), dtype=cv2.CV_8U)  # rounded and saturated, in one pass


def jpeg_round_trip(frame: np.ndarray, quality: int | None) -> np.ndarray:
    if quality is None:
        return frame
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("JPEG encoding of a camera frame failed")
    return cv2.cvtColor(cv2.imdecode(data, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def noise_pool(shape, rng: np.random.Generator) -> np.ndarray:
    """Unit normal values for `add_noise`: twice a frame's count, so windows overlap little."""
    return rng.standard_normal(2 * int(np.prod(shape)), dtype=np.float32)


@dataclass(frozen=True)
class Exposure:
    """One frame as the camera took it: `rendered` (the optics' image), where its noise starts in the
    noise pool (None without noise), and `delivered`, the frame after the effects. `develop(rendered,
    effects, pool, noise_start)` gives `delivered` again, bit for bit."""
    rendered: np.ndarray
    noise_start: int | None
    delivered: np.ndarray


def expose(frame: np.ndarray, effects: Effects, rng: np.random.Generator, pool: np.ndarray | None) -> Exposure:
    """The frame as the camera delivers it (the frame itself when `effects` change nothing); the one
    random draw is the noise's start in `pool`, which noise needs."""
    start = None
    if effects.noise > 0:
        if pool is None:
            raise ValueError("image effects: noise needs a noise pool (noise_pool)")
        start = int(rng.integers(pool.size - frame.size + 1))
    return Exposure(frame, start, develop(frame, effects, pool, start))


def develop(frame: np.ndarray, effects: Effects, pool: np.ndarray | None, noise_start: int | None) -> np.ndarray:
    """`frame` through the effects in a camera's order, the noise from `pool` at `noise_start`."""
    if effects.identity:
        return frame
    frame = blur(frame, effects.blur)
    if noise_start is not None:
        frame = add_noise(frame, effects.noise, pool, noise_start)
    return jpeg_round_trip(white_balance(frame, effects.white_balance), effects.jpeg_quality)
