"""The sort task's configuration (the [sort] table): its classes, their members and collection points.

Each class has one collection point, a dustpan like the sweeping task's (world/dustpan.py: same
inner size and walls, the scene's dustpan_inner and dustpan_wall) at its own centre and heading,
the heading being the way in, so that the opening faces the work area. The objects start in their
own region (`region_min`, `region_max`), wider than the sweeping task's so that up to
`max_objects` fit at `min_spacing` from each other.

In a TOML file (lwr --config):

    [sort]
    min_spacing = 0.1
    [[sort.classes]]
    name = "paper"
    members = ["paper_ball", "cardboard"]
    center = [0.37, -0.45]
    heading = -1.9508

What needs the scene (the pans on the table, apart, clear of the region and of the blade at the
task's own home pose, `home`) is checked by
`SweepConfig` (config.py), what needs the arm (every goal within reach) by `check_reach` (task.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from perception.outputs import finite_number

from ..limits import MAX_EPISODE_S
from ..world.layout import Layout
from ..world.trash import OBJECTS

BLADE_HALF = 0.08  # m: half the blade's length along y (urdf/lwr4plus_sweeper.urdf: 0.16 m)
BLADE_POINTS = np.linspace(-BLADE_HALF, BLADE_HALF, 9)  # m along the blade from its centre, where it may meet a wall
# m the blade's bottom must clear the tallest trash object by on a lifted approach
LIFT_CLEARANCE = 0.01


@dataclass(frozen=True)
class SortClass:
    """A class of trash objects and its collection point."""

    name: str
    members: tuple[str, ...]
    center: tuple[float, float]   # the pan's centre on the table, m in the base frame
    heading: float                # rad: the way into the pan (its opening faces the other way)

    def __post_init__(self):
        where = f"config field 'sort.classes' ({self.name!r})"
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ValueError(f"config field 'sort.classes': a class name must be a word, got {self.name!r}")
        members = tuple(self.members) if isinstance(self.members, (list, tuple)) else ()
        if not members:
            raise ValueError(f"{where}: 'members' must be a non-empty list of trash objects")
        for name in members:
            if not isinstance(name, str):
                raise ValueError(f"{where}: 'members' must be a list of object names, got {name!r} among them")
            if name not in OBJECTS:
                raise ValueError(f"{where}: unknown object {name!r}; known objects: {', '.join(OBJECTS)}")
        center = tuple(self.center) if isinstance(self.center, (list, tuple)) else ()
        if len(center) != 2 or not all(finite_number(v) for v in center):
            raise ValueError(f"{where}: 'center' must be two finite numbers (m), got {self.center!r}")
        if not finite_number(self.heading):
            raise ValueError(f"{where}: 'heading' must be a finite number (rad), got {self.heading!r}")
        object.__setattr__(self, "members", members)
        object.__setattr__(self, "center", tuple(float(v) for v in center))
        object.__setattr__(self, "heading", float(self.heading))


# A pan on either side of the start region, mirror images of each other, each opening towards the
# region's centre. Pushes then head nearly along -y or +y, across the narrow region, so objects side
# by side along x keep out of each other's way, and none passes within 0.42 m of the base, where
# the blade cannot reach down (a pan at (0.15, 0.58), beyond H, drew pushes from the region's near
# edge past the base: the IK lost the table and the gate stopped the arm on its following error).
# With both pans on one side, the way into the farther one passes the nearer one's walls.
DEFAULT_CLASSES = (
    SortClass("paper", ("paper_ball", "cardboard"), (0.45, -0.38), -1.753),
    SortClass("rest", ("bottle_cap", "sponge", "marker"), (0.45, 0.38), 1.753),
)


@dataclass(frozen=True)
class SortConfig:
    classes: tuple[SortClass, ...] = DEFAULT_CLASSES
    # where the arm starts (x, y, yaw), the sweeping task's H being where the +y pan lies: past the
    # region's far edge, the blade along y facing the base, clear of the objects
    home: tuple[float, float, float] = (0.70, 0.0, math.pi)
    # where the objects start, corner to corner: wide along x and narrow along y, so that objects lie
    # side by side across the pushes (which head to -y or +y), not in each other's way
    region_min: tuple[float, float] = (0.42, -0.08)
    region_max: tuple[float, float] = (0.62, 0.08)
    min_spacing: float = 0.12       # m between drawn starts' centres: the blade's half length and a footprint
    max_objects: int = 4            # objects on the table at once
    time_per_object: float = 12.0   # s of simulated time per object: the episode lasts n times this
    approach_lift: float = 0.06     # m the blade rises on its way to the next object, over the others

    def __post_init__(self):
        classes = tuple(_sort_class(c) for c in self.classes) if isinstance(self.classes, (list, tuple)) else ()
        if len(classes) < 2:
            raise ValueError("config field 'sort.classes' must hold at least two classes")
        object.__setattr__(self, "classes", classes)
        seen: dict[str, str] = {}
        for c in classes:
            if sum(d.name == c.name for d in classes) > 1:
                raise ValueError(f"config field 'sort.classes': class {c.name!r} is given twice")
            for name in c.members:
                if name in seen:
                    raise ValueError(f"config field 'sort.classes': object {name!r} is in both {seen[name]!r} "
                                     f"and {c.name!r}")
                seen[name] = c.name
        for name, n in (("region_min", 2), ("region_max", 2), ("home", 3)):
            value = tuple(getattr(self, name)) if isinstance(getattr(self, name), (list, tuple)) else ()
            if len(value) != n or not all(finite_number(v) for v in value):
                raise ValueError(f"config field 'sort.{name}' must be {n} finite numbers (m{', rad' if n == 3 else ''})")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        if not all(lo < hi for lo, hi in zip(self.region_min, self.region_max)):
            raise ValueError("config field 'sort.region_min' must lie below 'sort.region_max' in x and y")
        self._check_numbers()

    def _check_numbers(self) -> None:
        for f in fields(self):
            if f.name in ("min_spacing", "time_per_object", "approach_lift") and not (
                    finite_number(getattr(self, f.name)) and getattr(self, f.name) > 0):
                raise ValueError(f"config field 'sort.{f.name}' must be a positive number, got {getattr(self, f.name)!r}")
        if isinstance(self.max_objects, bool) or not isinstance(self.max_objects, int) or not 2 <= self.max_objects <= 4:
            raise ValueError(f"config field 'sort.max_objects' must be an integer in 2..4, got {self.max_objects!r}")
        if self.time_per_object * self.max_objects > MAX_EPISODE_S:
            raise ValueError(f"config field 'sort.time_per_object' ({self.time_per_object:g} s) times "
                             f"'sort.max_objects' ({self.max_objects}) exceeds an episode's {MAX_EPISODE_S:g} s")
        tallest = max(2 * spec.half_height for spec in OBJECTS.values())
        if not tallest + LIFT_CLEARANCE <= self.approach_lift <= 0.12:
            raise ValueError(f"config field 'sort.approach_lift' must lie in [{tallest + LIFT_CLEARANCE:g}, 0.12] m: "
                             "the lifted blade clears the tallest object and stays in the gate's workspace")

    def class_of(self, object_name: str) -> SortClass:
        """The class an object belongs to; a ValueError names an object no class holds."""
        for c in self.classes:
            if object_name in c.members:
                return c
        known = [name for c in self.classes for name in c.members]
        raise ValueError(f"object {object_name!r} is in no sort class; sorted objects: {', '.join(known)}")

    def check_kinds(self, kinds, whose: str) -> None:
        """A detector's maps must each name an object of a class: a ValueError names those that do not."""
        unknown = [str(k) for k in kinds if str(k) not in self.members]
        if unknown:
            raise ValueError(f"{whose} kinds {', '.join(unknown)} are in no [sort] class; sorted objects: "
                             f"{', '.join(self.members)}")

    @property
    def members(self) -> tuple[str, ...]:
        """Every object of every class, class by class."""
        return tuple(name for c in self.classes for name in c.members)


def _sort_class(value) -> SortClass:
    """A class as given: a SortClass, or a TOML table of its fields."""
    if isinstance(value, SortClass):
        return value
    if not isinstance(value, dict):
        raise ValueError(f"config field 'sort.classes' must be a list of tables ([[sort.classes]]), got {value!r}")
    known = {f.name for f in fields(SortClass)}
    if set(value) != known:
        raise ValueError(f"config field 'sort.classes': each class needs exactly the fields {sorted(known)}, "
                         f"got {sorted(value)}")
    return SortClass(**value)



def pan_layout(scene: Layout, sort_class: SortClass) -> Layout:
    """The scene with its dustpan at the class's collection point: its `goal` is where a sweep of
    that class ends, its `in_dustpan` judges what lies in the pan."""
    return replace(scene, dustpan_center=sort_class.center, dustpan_heading=sort_class.heading)


def pan_radius(scene: Layout) -> float:
    """Radius of the circle round a pan's outer walls, from its centre."""
    (w, d), (t, _) = scene.dustpan_inner, scene.dustpan_wall
    return math.hypot(w / 2 + t, d / 2 + t)


def check_scene(sort: SortConfig, scene: Layout) -> None:
    """The collection points on the table, apart from each other, from the start region and from
    the blade at H; the start region on the table."""
    if not all(scene.on_table(*corner) for corner in (sort.region_min, sort.region_max)):
        raise ValueError("config field 'sort.region_min'/'sort.region_max': the start region must lie on the table")
    r = pan_radius(scene)
    lo, hi = np.array(sort.region_min), np.array(sort.region_max)
    if not scene.on_table(*sort.home[:2]):
        raise ValueError(f"config field 'sort.home' {sort.home[:2]} must lie on the table")
    widest = max(spec.footprint_radius() for spec in OBJECTS.values())
    if _blade_distance(sort.home, lo, hi) < widest + LIFT_CLEARANCE:
        raise ValueError(f"config field 'sort.home': the blade at {sort.home} reaches over the start region")
    for i, c in enumerate(sort.classes):
        where = f"config field 'sort.classes' ({c.name!r})"
        off_table = ValueError(f"{where}: the collection point at {c.center} does not lie on the table")
        try:
            pan = pan_layout(scene, c)
        except ValueError:   # the Layout's own check: the pan's goal off the table
            raise off_table from None
        if not all(scene.on_table(*p) for p in pan_corners(pan)):
            raise off_table
        centre = np.array(c.center)
        if np.linalg.norm(centre - np.clip(centre, lo, hi)) < r:
            raise ValueError(f"{where}: the collection point at {c.center} overlaps the start region")
        if _blade_distance(sort.home, centre, centre) < r:
            raise ValueError(f"{where}: the collection point at {c.center} lies under the blade at 'sort.home'")
        for other in sort.classes[i + 1:]:
            if np.linalg.norm(centre - np.array(other.center)) < 2 * r:
                raise ValueError(f"{where}: the collection points of {c.name!r} and {other.name!r} overlap")


def _blade_distance(pose, lo, hi) -> float:
    """Distance of the blade at the planar tool pose (x, y, yaw) from the box lo-hi (a point where
    lo = hi), over points along its length (it runs across the yaw)."""
    x, y, yaw = pose
    along = np.array([-math.sin(yaw), math.cos(yaw)])
    points = np.array([x, y]) + BLADE_POINTS[:, None] * along
    return float(np.min(np.linalg.norm(points - np.clip(points, lo, hi), axis=1)))


def pan_corners(pan: Layout) -> np.ndarray:
    """The four outer corners (4, 2) of the pan of `pan` (a layout from pan_layout)."""
    (w, d), (t, _) = pan.dustpan_inner, pan.dustpan_wall
    c, s = math.cos(pan.dustpan_heading), math.sin(pan.dustpan_heading)
    along, across = np.array([c, s]), np.array([-s, c])
    return np.array([np.array(pan.dustpan_center) + a * (d / 2 + t) * along + b * (w / 2 + t) * across
                     for a in (-1, 1) for b in (-1, 1)])
