"""Where a training keeps its preprocessed frames: in memory, or in a file read per batch.

Both stores hold maps (N, 3, S, S) uint8 and answer `store[index]` (a 1-D index tensor) with
those rows as a uint8 tensor. `FrameFile` writes them to an unnamed temporary file (the system
removes it when it is closed or the process ends, so an interrupted training leaves nothing) and
reads a batch's rows with os.pread: they pass through the page cache, not the process' memory,
so a training's resident memory does not grow with its number of frames.
"""
from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import torch

STORES = ("memory", "disk")
CHUNK = 256   # frames handled at once where a whole store is transformed


class FrameFile:
    """Maps of one shape appended to a temporary file in `folder`, then read by row."""

    def __init__(self, folder: str | Path, map_shape: tuple[int, ...]):
        self.map_shape = tuple(map_shape)
        self.frame_bytes = int(np.prod(self.map_shape))
        self.folder = Path(folder)
        self._file = tempfile.TemporaryFile(dir=self.folder, prefix=".frames-")
        self.n = 0

    def append(self, maps: np.ndarray) -> None:
        maps = np.ascontiguousarray(maps, dtype=np.uint8)
        if maps.shape[1:] != self.map_shape:
            raise ValueError(f"FrameFile: maps of shape {maps.shape[1:]}, the store holds {self.map_shape}")
        self._file.write(maps.tobytes())
        self.n += maps.shape[0]

    @property
    def shape(self) -> tuple[int, ...]:
        return (self.n, *self.map_shape)

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, index: torch.Tensor) -> torch.Tensor:
        self._file.flush()
        rows = np.asarray(index, dtype=np.int64).reshape(-1)
        if rows.size and (rows.min() < 0 or rows.max() >= self.n):
            raise IndexError(f"FrameFile: rows {rows.min()}..{rows.max()} of {self.n}")
        out = np.empty((rows.size, *self.map_shape), dtype=np.uint8)
        fd, size = self._file.fileno(), self.frame_bytes
        for j, row in enumerate(rows):
            out[j] = np.frombuffer(os.pread(fd, size, int(row) * size), dtype=np.uint8).reshape(self.map_shape)
        return torch.from_numpy(out)

    def close(self) -> None:
        self._file.close()


class StoreBuilder:
    """Maps appended in order, ending (`done`) as a store of `kind`: "memory", a uint8 tensor, or
    "disk", a FrameFile in `folder`."""

    def __init__(self, kind: str, folder: str | Path | None, map_shape: tuple[int, ...]):
        if kind not in STORES or (kind == "disk" and folder is None):
            raise ValueError(f"frames: a store is 'memory' or 'disk' (with a folder), got {kind!r}")
        self.map_shape = tuple(map_shape)
        self._file = FrameFile(folder, map_shape) if kind == "disk" else None
        self._parts: list[np.ndarray] = []

    def append(self, maps: np.ndarray) -> None:
        if self._file is not None:
            self._file.append(maps)
        else:
            self._parts.append(np.asarray(maps, dtype=np.uint8))

    def done(self):
        if self._file is not None:
            return self._file
        if not self._parts:
            return torch.zeros((0, *self.map_shape), dtype=torch.uint8)
        return torch.from_numpy(np.concatenate(self._parts))


def store_kind(store) -> str:
    return "disk" if isinstance(store, FrameFile) else "memory"


def chunks(store, n: int | None = None, size: int = CHUNK) -> Iterator[tuple[torch.Tensor, np.ndarray]]:
    """(index, maps) of the store's rows in order, `size` rows at a time."""
    n = len(store) if n is None else n
    for start in range(0, n, size):
        index = torch.arange(start, min(start + size, n))
        yield index, store[index].numpy()


def transformed(store, fn: Callable[[torch.Tensor, np.ndarray], np.ndarray]):
    """A new store of the same kind (and folder) holding fn(index, maps) of every chunk of `store`."""
    folder = store.folder if isinstance(store, FrameFile) else None
    builder = StoreBuilder(store_kind(store), folder, tuple(store.shape[1:]))
    for index, maps in chunks(store):
        builder.append(fn(index, maps))
    return builder.done()
