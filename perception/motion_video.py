"""A motion's frames as one H.264 video coded in RGB (libx264rgb): the compact motion format of
perception/dataset.py.

At `crf` 0 the coding is lossless (x264's -qp 0 in RGB: no colour conversion, so the decoded
frames are the written ones bit for bit; the tests check it); a `crf` above 0 is x264's constant
rate factor in RGB, lossy, for scenes whose image noise a lossless coding cannot shrink. The
frames are decoded in order; `FrameReader` serves them by index, going on from the frame it gave
last and starting over only for an earlier one, so reading a motion front to back decodes it once.
"""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

CODEC = "libx264rgb"
PRESET = "medium"   # 3.0 MB for a default-scene motion where "ultrafast" wrote 4.9 MB (300 frames, lossless)


def coding_options(crf: int) -> list[str]:
    """x264's options for `crf` (0: lossless)."""
    if not isinstance(crf, int) or isinstance(crf, bool) or not 0 <= crf <= 51:
        raise ValueError(f"crf must be an integer in 0..51 (0: lossless), got {crf!r}")
    return ["-preset", PRESET] + (["-qp", "0"] if crf == 0 else ["-crf", str(crf)])


class VideoWriter:
    """Frames (H, W, 3) RGB uint8, all of one size, appended to a new video file."""

    def __init__(self, path: str | Path, fps: float, crf: int = 0):
        self.path, self.fps, self.options = Path(path), fps, coding_options(crf)
        self.shape: tuple | None = None
        self.count = 0
        self._sink = None

    def add(self, image: np.ndarray) -> None:
        import imageio_ffmpeg

        image = np.ascontiguousarray(image, dtype=np.uint8)
        if self._sink is None:
            if image.ndim != 3 or image.shape[2] != 3:
                raise ValueError(f"{self.path}: frames must be HxWx3 RGB, got shape {image.shape}")
            self.shape = image.shape
            self._sink = imageio_ffmpeg.write_frames(
                str(self.path), (image.shape[1], image.shape[0]), pix_fmt_in="rgb24", pix_fmt_out="rgb24",
                fps=self.fps, quality=None, codec=CODEC, macro_block_size=1, ffmpeg_log_level="error",
                output_params=self.options)
            self._sink.send(None)
        elif image.shape != self.shape:
            raise ValueError(f"{self.path}: frame {self.count} is {image.shape}, the first was {self.shape}")
        self._sink.send(image.tobytes())
        self.count += 1

    def close(self) -> None:
        """Finish the file (ffmpeg writes its end); nothing is written where no frame came."""
        if self._sink is not None:
            self._sink.close()
            self._sink = None


def unreadable(path: str | Path, error: Exception) -> ValueError:
    """One line for a video ffmpeg cannot read: the file and ffmpeg's last word on it (its whole log
    would be a page of build flags)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip() and "===" not in line]
    return ValueError(f"{path}: not a video that can be read ({lines[-1] if lines else type(error).__name__})")


def read_video(path: str | Path, shape: tuple[int, int, int]) -> Iterator[np.ndarray]:
    """The frames of `path` in order, each (H, W, 3) RGB uint8 of `shape`."""
    import imageio_ffmpeg

    frames = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24")
    try:
        size = tuple(next(frames)["size"])   # the stream's metadata: (width, height)
        if size != (shape[1], shape[0]):
            raise ValueError(f"{path}: frames of {size[0]}x{size[1]}, not the {shape[1]}x{shape[0]} of its "
                             "frames.json's width and height")
        for raw in frames:
            yield np.frombuffer(raw, dtype=np.uint8).reshape(shape).copy()
    except (OSError, RuntimeError) as error:   # imageio_ffmpeg's, for a file or a frame it cannot decode
        raise unreadable(path, error) from None
    finally:
        frames.close()


class FrameReader:
    """Frame `index` of a video of `count` frames: decoded onwards from the last one read."""

    def __init__(self, path: Path, shape: tuple[int, int, int], count: int):
        self.path, self.shape, self.count = path, shape, count
        self._frames: Iterator[np.ndarray] | None = None
        self._next, self._last = 0, None

    def read(self, index: int) -> np.ndarray:
        if not 0 <= index < self.count:
            raise IndexError(f"{self.path}: frame {index} of {self.count}")
        if self._last is not None and index == self._next - 1:
            return self._last.copy()
        if self._frames is None or index < self._next:
            self.close()
            self._frames, self._next = read_video(self.path, self.shape), 0
        while self._next <= index:
            frame = next(self._frames, None)
            if frame is None:
                raise ValueError(f"{self.path}: ends after {self._next} frames, expected {self.count}")
            self._last, self._next = frame, self._next + 1
        return self._last.copy()

    def close(self) -> None:
        if self._frames is not None:
            self._frames.close()
            self._frames, self._last = None, None
