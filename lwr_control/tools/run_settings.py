"""The settings that define a run's results, as its folder's manifest records them (DIR/run.json of
`lwr eval --out`, DIR/dataset.json of `lwr dataset generate`): input files by their digest, the
scene with its texture file's digest, the episode settings that shape frames and rows."""
from __future__ import annotations

import hashlib
from dataclasses import asdict
from pathlib import Path

from ..config import SweepConfig
from ..world.scenery import SceneOptions


def digest(path) -> str:
    """The first 16 hex digits of the file's SHA-256."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def scene_settings(scene: SceneOptions) -> dict:
    settings = scene.as_dict()
    if scene.table_texture is not None:
        settings["table_texture_sha256"] = digest(scene.table_texture)
    return settings


def episode_settings(config: SweepConfig) -> dict:
    """The config's fields, less those that change no result of a sweep (the video, the sort task's
    table). The frame pipelining changes a camera policy's (it sees each frame a period sooner
    without): recorded where it is off, so folders made before it was recorded stay resumable."""
    settings = {k: v for k, v in asdict(config).items() if k not in ("video", "sort", "pipelined_frames")}
    return settings if config.pipelined_frames else {**settings, "pipelined_frames": False}
