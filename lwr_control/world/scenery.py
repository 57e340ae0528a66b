"""The look of a scene: table texture, lights, camera offset and focal length, image effects, clutter.

Apart from the layout (config.SweepConfig.scene: where things are for the task), the scenery is
what a real lab varies and the perception must survive. `Scenery()` is the scene of the project's
first releases: its table texture and two lights, the exact camera, no effects, no distractors
(the base marker is in every scene, world/base_marker.py). `draw_scenery(seed, ...)` gives that
scene for seed 0 and draws any other seed's from DISTRIBUTION.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from perception.imaging import Effects

from . import distractors as clutter
from .camera import Camera
from .distractors import Distractor
from .layout import Layout
from .textures import FAMILIES, load_image

TODAY = "today"         # the table family of the first releases: MuJoCo's builtin flat texture with marks
FILE = "file"           # an image file stretched over the table top
NEUTRAL_K = 6500.0      # colour temperature of a white light (RGB 1, 1, 1)

DISTRIBUTION = {
    # table: a family drawn uniformly; its base colour between two ends (RGB 0..1) plus +-0.04 per
    # channel; `scale` in metres (wood: ring spacing, laminate: plank width, speckle: dot size,
    # plain: blotch size)
    "table": {
        "wood": {"colour": ((0.42, 0.26, 0.13), (0.82, 0.64, 0.42)), "scale": (0.006, 0.02)},
        "laminate": {"colour": ((0.45, 0.32, 0.2), (0.85, 0.78, 0.66)), "scale": (0.08, 0.2)},
        "speckle": {"colour": ((0.55, 0.55, 0.55), (0.92, 0.9, 0.86)), "scale": (0.002, 0.008)},
        "plain": {"colour": ((0.35, 0.38, 0.4), (0.92, 0.92, 0.9)), "scale": (0.05, 0.3)},
    },
    "colour_jitter": 0.04,
    # lights: 1 to 3 spotlights aimed at the table near the region, from an azimuth drawn over the
    # circle and an elevation above the table, `distance` from their aim; their total diffuse level
    # (and the headlight's) 0.5x to 1.5x the first releases' (key 0.6 + fill 0.3, headlight 0.4),
    # split at random between them; colour temperature per light; ambient level of the headlight
    "lights": {"number": (1, 3), "elevation_deg": (45.0, 85.0), "distance_m": (1.8, 2.6),
               "aim_jitter_m": 0.3, "intensity": (0.5, 1.5), "kelvin": (3000.0, 7500.0), "ambient": (0.2, 0.5)},
    # camera: offset from the calibrated pose per axis (its own frame, m and deg), focal length scale
    "camera": {"shift_m": 0.015, "turn_deg": 1.5, "focal": 0.03},
    # image effects: noise sigma (grey levels), blur sigma (px), JPEG with this probability and a
    # quality in the range, white balance gains per channel
    "effects": {"noise": (0.0, 4.0), "blur": (0.0, 0.7), "jpeg_share": 0.7, "jpeg_quality": (60, 95),
                "white_balance": (0.92, 1.08)},
}


@dataclass(frozen=True)
class TableLook:
    family: str = TODAY                              # TODAY, FILE or one of textures.FAMILIES
    colour: tuple[float, float, float] = (0.78, 0.74, 0.66)
    scale: float = 0.0                               # m (see DISTRIBUTION); unused by TODAY and FILE
    seed: int = 0                                    # the procedural texture's
    path: str | None = None                          # FILE's image

    def __post_init__(self):
        if self.family not in (TODAY, FILE, *FAMILIES):
            raise ValueError(f"unknown table family {self.family!r}; known: {', '.join((TODAY, FILE, *FAMILIES))}")
        if (self.family == FILE) != (self.path is not None):
            raise ValueError("a table texture file goes with the family 'file' alone")
        object.__setattr__(self, "colour", tuple(float(c) for c in self.colour))


@dataclass(frozen=True)
class Light:
    pos: tuple[float, float, float]
    dir: tuple[float, float, float]
    intensity: float                                 # diffuse level of a white light
    kelvin: float = NEUTRAL_K

    def __post_init__(self):
        object.__setattr__(self, "pos", tuple(float(c) for c in self.pos))
        object.__setattr__(self, "dir", tuple(float(c) for c in self.dir))

    @property
    def diffuse(self) -> list[float]:
        return [self.intensity * c for c in kelvin_rgb(self.kelvin)]


TODAY_LIGHTS = (Light((0.5, 0.3, 2.2), (0.0, -0.1, -1.0), 0.6), Light((1.6, -0.6, 1.6), (-0.6, 0.3, -0.7), 0.3))


@dataclass(frozen=True)
class Scenery:
    seed: int = 0                                    # seeds the image effects' noise at every reset
    table: TableLook = TableLook()
    lights: tuple[Light, ...] = TODAY_LIGHTS
    ambient: float = 0.35                            # the headlight's ambient level
    headlight: float = 0.4                           # its diffuse level
    camera_offset: tuple[float, ...] = (0.0,) * 6    # DX DY DZ (m) DROLL DPITCH DYAW (deg), see camera.py
    focal_scale: float = 1.0
    effects: Effects = Effects()
    distractors: tuple[Distractor, ...] = field(default=())

    def camera(self, base: Camera = Camera()) -> Camera:
        """The camera as this scene has it: `base` moved by the scenery's offset and focal scale
        (`base` itself where the scenery has neither)."""
        if self.camera_offset == (0.0,) * 6 and self.focal_scale == 1.0:
            return base
        return replace(base, offset=self.camera_offset, focal_scale=self.focal_scale)

    def as_dict(self) -> dict:
        """JSON's types (lists, not tuples), so a record compares equal to the file it is written to."""
        return _lists(asdict(self))

    @classmethod
    def from_dict(cls, d: dict) -> "Scenery":
        return cls(seed=int(d["seed"]), table=TableLook(**d["table"]), lights=tuple(Light(**x) for x in d["lights"]),
                   ambient=d["ambient"], headlight=d["headlight"], camera_offset=tuple(d["camera_offset"]),
                   focal_scale=d["focal_scale"], effects=Effects(**d["effects"]),
                   distractors=tuple(Distractor(**x) for x in d["distractors"]))


def _lists(obj):
    if isinstance(obj, dict):
        return {k: _lists(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_lists(v) for v in obj]
    return obj


def kelvin_rgb(kelvin: float) -> tuple[float, float, float]:
    """Relative RGB of a black body at `kelvin`, white (exactly 1, 1, 1) at NEUTRAL_K (Planck's law
    at 610, 550 and 465 nm, normalised by the neutral light's)."""
    def planck(k):
        lam = np.array([610e-9, 550e-9, 465e-9])
        return 1.0 / (lam ** 5 * (np.exp(1.4388e-2 / (lam * k)) - 1.0))
    rgb = planck(float(kelvin)) / planck(NEUTRAL_K)
    return tuple(float(c) for c in rgb / rgb.max())


def _draw_table(rng: np.random.Generator) -> TableLook:
    family = FAMILIES[int(rng.integers(len(FAMILIES)))]
    spec = DISTRIBUTION["table"][family]
    lo, hi = (np.array(c) for c in spec["colour"])
    j = DISTRIBUTION["colour_jitter"]
    colour = np.clip(lo + rng.uniform() * (hi - lo) + rng.uniform(-j, j, size=3), 0.0, 1.0)
    return TableLook(family, tuple(colour), float(rng.uniform(*spec["scale"])), int(rng.integers(2**31)))


def _draw_lights(rng: np.random.Generator, layout: Layout) -> tuple[tuple[Light, ...], float, float]:
    spec = DISTRIBUTION["lights"]
    n = int(rng.integers(spec["number"][0], spec["number"][1] + 1))
    level = rng.uniform(*spec["intensity"])
    share = rng.dirichlet(np.full(n, 3.0))  # no light all but off
    centre = (np.array(layout.region_min) + np.array(layout.region_max)) / 2
    lights = []
    for k in range(n):
        aim = np.append(centre + rng.uniform(-1, 1, size=2) * spec["aim_jitter_m"], 0.0)
        azimuth, elevation = rng.uniform(0, 2 * np.pi), np.radians(rng.uniform(*spec["elevation_deg"]))
        towards = np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
        pos = aim + rng.uniform(*spec["distance_m"]) * towards
        lights.append(Light(tuple(map(float, pos)), tuple(map(float, -towards)), float(0.9 * level * share[k]),
                            float(rng.uniform(*spec["kelvin"]))))
    return tuple(lights), float(rng.uniform(*spec["ambient"])), float(0.4 * level)


def _draw_effects(rng: np.random.Generator) -> Effects:
    spec = DISTRIBUTION["effects"]
    quality = int(rng.integers(spec["jpeg_quality"][0], spec["jpeg_quality"][1] + 1))
    return Effects(noise=float(rng.uniform(*spec["noise"])), blur=float(rng.uniform(*spec["blur"])),
                   jpeg_quality=quality if rng.uniform() < spec["jpeg_share"] else None,
                   white_balance=tuple(float(g) for g in rng.uniform(*spec["white_balance"], size=3)))


def draw_scenery(seed: int, layout: Layout = Layout(), distractors: int = 0, table_texture: str | Path | None = None,
                 camera_offset=None, camera: Camera = Camera()) -> Scenery:
    """Seed 0: `Scenery()`; another seed: a scene drawn from DISTRIBUTION. The options replace the
    drawn fields: `distractors` objects placed off the path (distractors.place), `table_texture` an
    image file, `camera_offset` six numbers (see camera.py)."""
    seed = int(seed)
    if seed < 0:
        raise ValueError(f"--scene-seed must be a non-negative integer, got {seed}")
    rng = np.random.default_rng([seed, 13])
    scenery = Scenery()
    if seed != 0:
        c = DISTRIBUTION["camera"]
        offset = np.concatenate([rng.uniform(-c["shift_m"], c["shift_m"], 3), rng.uniform(-c["turn_deg"], c["turn_deg"], 3)])
        lights, ambient, headlight = _draw_lights(rng, layout)
        scenery = Scenery(seed, _draw_table(rng), lights, ambient, headlight, tuple(map(float, offset)),
                          float(1.0 + rng.uniform(-c["focal"], c["focal"])), _draw_effects(rng))
    if table_texture is not None:
        scenery = replace(scenery, table=TableLook(FILE, path=str(table_texture)))
    if camera_offset is not None:
        scenery = replace(scenery, camera_offset=tuple(float(v) for v in camera_offset))
    placed = clutter.place(distractors, layout, scenery.camera(camera), np.random.default_rng([seed, 17]))
    return replace(scenery, distractors=placed)


@dataclass(frozen=True)
class SceneOptions:
    """The scene options of the commands (--scene-seed, --table-texture, --camera-offset,
    --distractors), checked on construction; `seed` None: a new scene per episode or motion;
    `distractors` None: 0 to MAX_DISTRACTORS of them, drawn with each scene's seed (for training data)."""

    seed: int | None = 0
    table_texture: str | None = None
    camera_offset: tuple[float, ...] | None = None
    distractors: int | None = 0

    def __post_init__(self):
        if self.seed is not None and not (isinstance(self.seed, (int, np.integer)) and self.seed >= 0):
            raise ValueError(f"--scene-seed must be a non-negative integer or 'random', got {self.seed!r}")
        if self.distractors is not None and not (
                isinstance(self.distractors, (int, np.integer)) and 0 <= self.distractors <= clutter.MAX_DISTRACTORS):
            raise ValueError(f"--distractors must be an integer in 0..{clutter.MAX_DISTRACTORS}, got {self.distractors}")
        if self.table_texture is not None:
            object.__setattr__(self, "table_texture", str(self.table_texture))
            load_image(self.table_texture)
        if self.camera_offset is not None:
            object.__setattr__(self, "camera_offset", tuple(float(v) for v in self.camera_offset))
            try:
                Camera(offset=self.camera_offset)
            except ValueError as exc:
                raise ValueError(f"--camera-offset: {exc}") from None

    def scene_seed(self, run_seed: int = 0, index: int = 0) -> int:
        """The scene seed of episode or motion `index` of a run seeded `run_seed`."""
        if self.seed is not None:
            return int(self.seed)
        return int(np.random.default_rng([run_seed, index, 3]).integers(1, 2**31))

    def scenery(self, layout: Layout = Layout(), run_seed: int = 0, index: int = 0) -> Scenery:
        seed = self.scene_seed(run_seed, index)
        count = self.distractors
        if count is None:
            count = int(np.random.default_rng([seed, 4]).integers(0, clutter.MAX_DISTRACTORS + 1))
        return draw_scenery(seed, layout, count, self.table_texture, self.camera_offset)

    def as_dict(self) -> dict:
        return {"scene_seed": "random" if self.seed is None else int(self.seed), "table_texture": self.table_texture,
                "camera_offset": None if self.camera_offset is None else list(self.camera_offset),
                "distractors": "random" if self.distractors is None else int(self.distractors)}
