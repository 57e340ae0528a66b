"""A camera frame (or crop) as it travels to the perception server (remote.py): a JSON header with
its shape and dtype, then its raw pixels."""
from __future__ import annotations

import json
import math

import numpy as np


def encode_frame(image: np.ndarray) -> list[bytes]:
    """A camera frame as [header, pixels]: the header gives shape and dtype, the pixels are raw bytes."""
    image = np.ascontiguousarray(image)
    header = json.dumps({"shape": list(image.shape), "dtype": image.dtype.str}).encode()
    return [header, image.data]


def decode_frame(header: bytes, data: bytes) -> np.ndarray:
    """The frame back from [header, pixels]; it must be an HxWx3 uint8 RGB image (a read-only view)."""
    try:
        meta = json.loads(header)
        shape, dtype = tuple(int(n) for n in meta["shape"]), np.dtype(meta["dtype"])
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"bad frame header {header[:80]!r}: {exc}") from None
    if dtype != np.uint8 or len(shape) != 3 or shape[2] != 3 or min(shape) < 1:
        raise ValueError(f"bad frame: shape {list(shape)} dtype {dtype}; expected an HxWx3 uint8 RGB image")
    if len(data) != math.prod(shape):
        raise ValueError(f"bad frame: {len(data)} bytes for shape {list(shape)} ({math.prod(shape)} expected)")
    return np.frombuffer(data, dtype=np.uint8).reshape(shape)
