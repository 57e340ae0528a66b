"""The one configuration of the stack, typed and validated in one place; loadable from a TOML file.

`SweepConfig` holds the episode's own settings (the [episode] table: duration, rates, DMP, the
perception's watchdog, video) and composes the gate's ([gate]), the IK's ([ik]), the perception
filters' ([filter]), the scene's ([scene]: the table, H, the region, the dustpan) and the sort
task's ([sort]: its classes, their members and collection points, lwr_control/sort/config.py) settings.
"""
from __future__ import annotations

import os
import stat
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from perception import FilterConfig
from perception.outputs import finite_number
from safety.bounds import bounded

from .ik import IKConfig
from .limits import MAX_EPISODE_S
from .sort.config import SortConfig, check_scene as check_sort_scene
from .world.layout import Layout

# the filters' protections stay on: without them a frame that does not show the trash, or a jump
# no object makes, would steer the arm
FILTER_BOUNDS = {
    "min_confidence": (0.1, 1.0),   # a flat map's window mass is 0.042 (perception/filters.py)
    "max_jump_px": (0.5, 50.0),     # pixels of a 200x200 frame: a larger bound rejects no jump
    "confirm_frames": (2, 30),      # one frame would confirm any jump at once
    "max_rejections": (2, 60),      # two seconds of 30 Hz frames at most before a new fix is taken
}
MAX_TABLE_M = 1.5  # the table's corners, from the base: the LWR 4+ reaches less than 1 m
# the episode's clock and its DMP: outside these an episode is hours of ticks, or a DMP that ends
# (or whose phase decays) in a fraction of a tick
EPISODE_BOUNDS = {
    "control_dt": (0.0005, 0.05),   # s: 20 Hz to 2 kHz
    "physics_dt": (0.0001, 0.05),
    "camera_fps": (1.0, 2000.0),    # at most the control rate too (_check_rates)
    "dmp_K": (1.0, 1e4),
    "dmp_tau": (0.5, 60.0),         # s
    "dmp_alpha": (0.5, 50.0),
}
# the dustpan's inner size and walls (scene.dustpan_*), each side in m: a pan the blade fits into
DUSTPAN_BOUNDS = {"dustpan_inner": (0.05, 0.6), "dustpan_wall": (0.002, 0.2)}


@dataclass(frozen=True)
class GateConfig:
    """The safety gate's settings (the [gate] table), each held within its hard bound
    (safety/bounds.py): no value switches a protection off."""

    margin: float = 0.02            # rad kept clear of each joint's limits
    # s past the perception's timeout the arm may stand still on an old perception (the object hidden
    # for a moment, by a hand): the DMP's clock stops first; the watchdog latches if the target does
    # not slow to rest in its window, moves after, or the hold runs out (safety/checks/watchdog.py);
    # 0: the stop latches at the timeout
    max_hold: float = 1.0
    max_target_step: float = 0.2    # rad per tick: a larger jump of the IK's target is a fault
    following_error: float = 0.05   # rad the measured joints may lag the command (nominal: ~1e-3)
    following_time: float = 0.01    # s over that lag before it is a fault (then a stop is requested)
    workspace_height: float = 0.15  # m above the table the tool may go; the sweep keeps it at tool_height
    # m below the table top the tool may be commanded: a joint-space brake leaves the sweeping plane,
    # and from sweeping speed its rest pose was seen 12 mm below it (6 mm under the table top)
    contact_allowance: float = 0.02

    def __post_init__(self):
        for f in fields(self):
            bounded(f.name, getattr(self, f.name), f"config field 'gate.{f.name}'")


@dataclass(frozen=True)
class SweepConfig:
    duration: float = 10.0       # s of simulated time
    control_dt: float = 0.002    # s, 500 Hz control
    physics_dt: float = 0.002    # s, MuJoCo step
    camera_fps: float = 30.0     # camera frames per second, at most the control rate
    dmp_K: float = 300.0         # DMP stiffness; D is critical
    dmp_tau: float = 6.0         # s, DMP temporal scale
    dmp_alpha: float = 5.0       # canonical decay: s = exp(-alpha t / tau)
    perception_timeout: float = 0.2  # s: an older perception result stops a moving arm (6 camera frames)
    video: bool = True           # write episode.mp4
    # perceive each frame at the next camera tick, rendered meanwhile (lwr_control/episode/frame_pipeline.py)
    pipelined_frames: bool = True
    # the camera policy sees the network's square rendered on its own, at twice its input size
    # (policies/cnn.py); false: cut from the whole 640x480 frame (for comparison, as lwr bench does)
    crop_render: bool = True
    gate: GateConfig = field(default_factory=GateConfig)
    ik: IKConfig = field(default_factory=IKConfig)
    filter: FilterConfig = field(default_factory=FilterConfig)
    scene: Layout = field(default_factory=Layout)
    sort: SortConfig = field(default_factory=SortConfig)  # the sort task's (--task sort) classes and pans

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and not (finite_number(value) and value > 0):
                raise ValueError(f"config field {f.name!r} must be a positive number, got {value!r}")
            if f.type == "bool" and not isinstance(value, bool):
                raise ValueError(f"config field {f.name!r} must be true or false, got {value!r}")
        bounded("max_age", self.perception_timeout, "config field 'perception_timeout'")
        for name, kind in PARTS.items():
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"config field {name!r} must be a {kind.__name__}, got {getattr(self, name)!r}")
        for name, (lower, upper) in EPISODE_BOUNDS.items():   # first: the rates below divide by them
            if not lower <= getattr(self, name) <= upper:
                raise ValueError(f"config field {name!r} = {getattr(self, name)!r} lies outside "
                                 f"[{lower:g}, {upper:g}]")
        if self.duration > MAX_EPISODE_S:
            raise ValueError(f"config field 'duration' must be at most {MAX_EPISODE_S:g} s, got {self.duration:g}")
        if self.duration < self.control_dt:
            raise ValueError(f"config field 'duration' must be at least one control tick ({self.control_dt:g} s), "
                             f"got {self.duration:g}")
        self._check_rates()
        self._check_filters()
        self._check_scene()

    def _check_rates(self) -> None:
        rate = 1.0 / self.control_dt
        if abs(rate - round(rate)) > 1e-6:
            raise ValueError(f"config field 'control_dt' ({self.control_dt}) must give a whole rate in Hz")
        if self.camera_fps > rate:
            raise ValueError(f"config field 'camera_fps' ({self.camera_fps}) exceeds the control rate ({rate:g} Hz)")
        ticks = round(self.gate.following_time / self.control_dt)
        if ticks < 1 or ticks * self.control_dt > 0.1:
            raise ValueError(f"config field 'gate.following_time' ({self.gate.following_time}) must span 1 to "
                             f"{int(0.1 / self.control_dt)} control ticks")
        frame_age = self.max_frame_age
        if self.perception_timeout <= frame_age:
            raise ValueError(f"config field 'perception_timeout' ({self.perception_timeout}) must exceed the age of "
                             f"a frame at {self.camera_fps:g} Hz ({frame_age:.3f} s): every run would stop")
        substeps = self.control_dt / self.physics_dt
        if abs(substeps - round(substeps)) > 1e-9 or round(substeps) < 1:
            raise ValueError(f"config field 'control_dt' ({self.control_dt}) must be a whole multiple of "
                             f"'physics_dt' ({self.physics_dt})")

    def _check_filters(self) -> None:
        for name in ("confidence_gate", "jump_rejection"):
            if getattr(self.filter, name) is not True:
                raise ValueError(f"config field 'filter.{name}' cannot be switched off: it keeps frames that do "
                                 "not show the trash from steering the arm")
        for name, (lower, upper) in FILTER_BOUNDS.items():
            value = getattr(self.filter, name)
            if not lower <= value <= upper:
                raise ValueError(f"config field 'filter.{name}' = {value!r} is outside its hard bound "
                                 f"[{lower:g}, {upper:g}]: beyond it a jump or a frame without the trash steers the arm")

    def _check_scene(self) -> None:
        for name in ("table_min", "table_max"):
            if not all(finite_number(v) and abs(v) <= MAX_TABLE_M for v in getattr(self.scene, name)):
                raise ValueError(f"config field 'scene.{name}' must lie within {MAX_TABLE_M} m of the base: the "
                                 "table bounds the workspace box")
        for name, (lower, upper) in DUSTPAN_BOUNDS.items():
            if not all(lower <= v <= upper for v in getattr(self.scene, name)):
                raise ValueError(f"config field 'scene.{name}' = {list(getattr(self.scene, name))} must lie in "
                                 f"[{lower:g}, {upper:g}] m each")
        check_sort_scene(self.sort, self.scene)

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
    def max_frame_age(self) -> float:
        """s: the oldest a fresh frame's perception is (the frame perceived a camera tick later when
        pipelined)."""
        return (2.0 if self.pipelined_frames else 1.0) / self.camera_fps

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration / self.control_dt))

    @classmethod
    def from_toml(cls, path: str | Path, **overrides) -> "SweepConfig":
        """Read the [episode], [gate], [ik], [filter], [scene] and [sort] tables of a TOML file; keyword overrides
        of episode fields win (e.g. from the command line)."""
        path = Path(path)
        try:
            document = tomllib.loads(_read_text(path))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"config file {path}: {exc}") from None
        except UnicodeDecodeError:
            raise ValueError(f"config file {path}: not a UTF-8 text file") from None
        unknown_tables = set(document) - {"episode", *PARTS}
        if unknown_tables:
            raise ValueError(f"config file {path}: unknown table(s) {sorted(unknown_tables)}; "
                             f"known: episode, {', '.join(PARTS)}")
        episode = _table(path, document, "episode", cls, exclude=set(PARTS))
        tables = {name: _table(path, document, name, kind) for name, kind in PARTS.items()}
        for name, kind in PARTS.items():  # the [episode] fields are checked by SweepConfig itself
            _check_types(path, name, kind, tables[name])
        try:
            parts = {name: kind(**_tuples(tables[name])) for name, kind in PARTS.items()}
            config = cls(**episode, **parts)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"config file {path}: {exc}") from None
        return replace(config, **{k: v for k, v in overrides.items() if v is not None})


PARTS = {"gate": GateConfig, "ik": IKConfig, "filter": FilterConfig, "scene": Layout, "sort": SortConfig}


# what a TOML value must be, by the field's annotation: (test, what to say)
TYPES = {"float": (finite_number, "a finite number"),
         "int": (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
         "bool": (lambda v: isinstance(v, bool), "true or false"),
         "tuple[float, float]": (lambda v: isinstance(v, list) and len(v) == 2 and all(map(finite_number, v)),
                                 "a list of 2 finite numbers"),
         "tuple[float, float, float]": (lambda v: isinstance(v, list) and len(v) == 3 and all(map(finite_number, v)),
                                        "a list of 3 finite numbers")}


def _check_types(path: Path, name: str, config_class, table: dict) -> None:
    """Each value of the [name] table of the type its field is annotated with (the nested tables of
    a field such as sort.classes are checked by their class; a [name] that is no table, by _table)."""
    if not isinstance(table, dict):
        return
    for f in fields(config_class):
        if f.name in table and str(f.type) in TYPES:
            test, what = TYPES[str(f.type)]
            if not test(table[f.name]):
                raise ValueError(f"config file {path}: field '{name}.{f.name}' must be {what}, got {table[f.name]!r}")


def _tuples(table: dict) -> dict:
    """TOML arrays as the tuples the frozen configurations hold."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in table.items()}


MAX_CONFIG_BYTES = 1 << 20   # a settings file is a few hundred bytes; /dev/zero or a log given by mistake is not


def _read_text(path: Path) -> str:
    """The file's text, if it is a regular file of at most MAX_CONFIG_BYTES (OSError otherwise)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)   # non-blocking: a named pipe would wait for a writer
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise OSError("not a regular file")
    with os.fdopen(fd, "rb") as f:
        data = f.read(MAX_CONFIG_BYTES + 1)
    if len(data) > MAX_CONFIG_BYTES:
        raise OSError(f"larger than {MAX_CONFIG_BYTES >> 20} MB: not a settings file")
    return data.decode()


def _table(path: Path, document: dict, name: str, config_class, exclude=frozenset()) -> dict:
    """The document's [name] table, whose keys must be fields of config_class."""
    table = document.get(name, {})
    if not isinstance(table, dict):
        raise ValueError(f"config file {path}: {name!r} must be a table ([{name}])")
    known = {f.name for f in fields(config_class)} - set(exclude)
    unknown = set(table) - known
    if unknown:
        raise ValueError(f"config file {path}: unknown field(s) {sorted(unknown)} in [{name}]; known: {sorted(known)}")
    return table
