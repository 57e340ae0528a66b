"""A compact motion's image effects kept as a recipe, so that noisy frames code as small as clean ones.

The camera's noise (perception/imaging.py) is random in every pixel and no lossless coding shrinks
it: a drawn scene's motion took 271 MB losslessly against 3 MB for its frames as rendered. A
simulated camera's noise is a window of a seeded pool, though, so a compact motion can store the
frames as rendered (frames.mkv) and, in frames.json's "effects", what develops them again:

    effects        the scene's Effects (noise and blur sigma, JPEG quality, white balance)
    noise_seed     the seed of the noise pool (imaging.noise_pool of the frame's shape)
    noise_starts   per stream ("imgs", "backgrounds"), each frame's window start in the pool (or null)
    crc32          per stream, each delivered frame's CRC-32, which the reader checks

`exposure` gives the frame the camera delivered, bit for bit; a CRC that differs (a numpy or OpenCV
that draws or codes otherwise than the one that wrote the motion) is an error naming the frame.
"""
from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass, field

import numpy as np

from .imaging import Effects, Exposure, develop, noise_pool

STREAMS = ("imgs", "backgrounds")


@dataclass
class EffectsTrack:
    effects: Effects
    noise_seed: list[int]
    shape: tuple[int, int, int]
    noise_starts: dict = field(default_factory=lambda: {s: [] for s in STREAMS})
    crc32: dict = field(default_factory=lambda: {s: [] for s in STREAMS})
    _pool: np.ndarray | None = field(default=None, repr=False, compare=False)

    def record(self, stream: str, exposure: Exposure) -> np.ndarray:
        """Note the next frame of `stream`; returns the frame as rendered, the one to code."""
        self.noise_starts[stream].append(exposure.noise_start)
        self.crc32[stream].append(_crc(exposure.delivered))
        return exposure.rendered

    def exposure(self, stream: str, index: int, rendered: np.ndarray) -> Exposure:
        """Frame `index` of `stream` developed again from `rendered`; ValueError if its CRC differs."""
        start = self.noise_starts[stream][index]
        if start is not None and self._pool is None:
            self._pool = noise_pool(self.shape, np.random.default_rng(self.noise_seed))
        frame = develop(rendered, self.effects, self._pool, start)
        if _crc(frame) != self.crc32[stream][index]:
            raise ValueError(f"frame {index} of {stream!r}: its image effects developed again do not give the "
                             "recorded frame (CRC-32 differs: another numpy or OpenCV than the writer's?)")
        return Exposure(rendered, start, frame)

    def fresh(self) -> "EffectsTrack":
        """A track of the same effects and noise pool with no frame yet (for a copy of the motion)."""
        return EffectsTrack(self.effects, list(self.noise_seed), self.shape)

    def as_dict(self) -> dict:
        return {"effects": {**asdict(self.effects), "white_balance": list(self.effects.white_balance)},
                "noise_seed": list(self.noise_seed), "noise_starts": self.noise_starts, "crc32": self.crc32}

    @classmethod
    def from_dict(cls, d, shape: tuple[int, int, int], frames: dict[str, int]) -> "EffectsTrack":
        """Read frames.json's "effects"; ValueError names the field that is wrong. `frames`: the
        count each stored stream must have."""
        if not isinstance(d, dict):
            raise ValueError("field 'effects' must be an object")
        try:
            effects = Effects(**d["effects"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"field 'effects.effects' is not a set of image effects ({exc})") from None
        seed = d.get("noise_seed")
        if not (isinstance(seed, list) and seed and all(_natural(v) for v in seed)):
            raise ValueError(f"field 'effects.noise_seed' must be a list of integers >= 0, got {seed!r}")
        size = int(np.prod(shape))   # the pool holds twice a frame: a window starts at most here
        for key in ("noise_starts", "crc32"):
            if not isinstance(d.get(key), dict):
                raise ValueError(f"field 'effects.{key}' must be an object of lists per stream, got {d.get(key)!r}")
        for stream, count in frames.items():
            starts, crcs = d["noise_starts"].get(stream), d["crc32"].get(stream)
            if not (isinstance(starts, list) and len(starts) == count
                    and all(v is None or (_natural(v) and v <= size) for v in starts)):
                raise ValueError(f"field 'effects.noise_starts.{stream}' must list {count} window starts in 0..{size} or null")
            if not (isinstance(crcs, list) and len(crcs) == count and all(_natural(v) for v in crcs)):
                raise ValueError(f"field 'effects.crc32.{stream}' must list {count} integers >= 0")
        return cls(effects, seed, tuple(shape), {s: list(d["noise_starts"].get(s, [])) for s in STREAMS},
                   {s: list(d["crc32"].get(s, [])) for s in STREAMS})


def _natural(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _crc(frame: np.ndarray) -> int:
    return zlib.crc32(np.ascontiguousarray(frame).data)
