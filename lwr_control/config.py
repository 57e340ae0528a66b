"""Typed configuration of an episode, validated in one place; loadable from a TOML file."""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path


@dataclass(frozen=True)
class EpisodeConfig:
    duration: float = 10.0       # s of simulated time
    control_dt: float = 0.002    # s, 500 Hz control
    physics_dt: float = 0.002    # s, MuJoCo step
    camera_fps: float = 30.0     # camera frames per second (must divide the control rate)
    dmp_K: float = 300.0         # DMP stiffness; D is critical
    dmp_tau: float = 6.0         # s, DMP temporal scale
    dmp_alpha: float = 5.0       # canonical decay: s = exp(-alpha t / tau)
    perception_timeout: float = 0.2  # s: an older perception result stops the arm (6 camera frames)
    video: bool = True           # write episode.mp4
    # perceive each frame at the next camera tick, rendered meanwhile (lwr_control/frame_pipeline.py)
    pipelined_frames: bool = True

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"config field {f.name!r} must be a positive number, got {value!r}")
        rate = 1.0 / self.control_dt
        if abs(rate - round(rate)) > 1e-6:
            raise ValueError(f"config field 'control_dt' ({self.control_dt}) must give a whole rate in Hz")
        if self.camera_fps > rate:
            raise ValueError(f"config field 'camera_fps' ({self.camera_fps}) exceeds the control rate ({rate:g} Hz)")

    @property
    def control_rate(self) -> int:
        return int(round(1.0 / self.control_dt))

    def camera_frame(self, tick: int) -> int:
        """Index of the camera frame current at a control tick: frame n is taken at the first tick at
        or after n / camera_fps, so 30 Hz frames on a 500 Hz clock keep the exact mean rate."""
        return int(tick * self.camera_fps // self.control_rate)

    def is_camera_tick(self, tick: int) -> bool:
        return tick == 0 or self.camera_frame(tick) != self.camera_frame(tick - 1)

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration / self.control_dt))

    @classmethod
    def from_toml(cls, path: str | Path, **overrides) -> "EpisodeConfig":
        """Read the [episode] table of a TOML file; keyword overrides win (e.g. from the command line)."""
        path = Path(path)
        try:
            table = tomllib.loads(path.read_text()).get("episode", {})
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"config file {path}: {exc}") from None
        except UnicodeDecodeError:
            raise ValueError(f"config file {path}: not a UTF-8 text file") from None
        if not isinstance(table, dict):
            raise ValueError(f"config file {path}: 'episode' must be a table ([episode])")
        known = {f.name for f in fields(cls)}
        unknown = set(table) - known
        if unknown:
            raise ValueError(f"config file {path}: unknown field(s) {sorted(unknown)} in [episode]; "
                             f"known: {sorted(known)}")
        for f in fields(cls):  # __post_init__ checks the numbers, where true would pass as 1
            if f.name in table and (f.type == "bool") != isinstance(table[f.name], bool):
                what = "true or false" if f.type == "bool" else "a number"
                raise ValueError(f"config file {path}: field {f.name!r} must be {what}, got {table[f.name]!r}")
        try:
            config = cls(**table)
        except ValueError as exc:
            raise ValueError(f"config file {path}: {exc}") from None
        return replace(config, **{k: v for k, v in overrides.items() if v is not None})
