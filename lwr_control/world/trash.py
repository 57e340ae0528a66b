"""Trash objects: the thesis' marker object and four 'real' objects of different shape and look.

Each object owns its MJCF fragment (geoms, textures, materials); the world attaches one of them
with a free joint. Sizes in metres, masses in kilograms.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from dm_control import mjcf


@dataclass(frozen=True)
class Part:
    type: str                       # box, sphere or cylinder
    size: tuple[float, ...]         # MuJoCo half-sizes
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    material: str = ""


@dataclass(frozen=True)
class Texture:
    builtin: str                    # MuJoCo builtin texture: checker, flat, gradient
    rgb1: tuple[float, float, float]
    rgb2: tuple[float, float, float]
    mark: str = "none"
    markrgb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    random: float = 0.0
    size: int = 64


@dataclass(frozen=True)
class TrashSpec:
    name: str
    parts: tuple[Part, ...]
    textures: dict = field(default_factory=dict)   # material name -> Texture
    mass: float = 0.05
    half_height: float = 0.02       # resting height of the centre above the table
    rolling: bool = False           # round objects get rolling friction so they stop

    def footprint_radius(self) -> float:
        """Radius of the object's outline seen from above (for placement checks)."""
        r = 0.0
        for p in self.parts:
            extent = (p.size[0] ** 2 + p.size[1] ** 2) ** 0.5 if p.type == "box" else p.size[0]
            r = max(r, extent + (p.pos[0] ** 2 + p.pos[1] ** 2) ** 0.5)
        return r


OBJECTS: dict[str, TrashSpec] = {spec.name: spec for spec in (
    TrashSpec("marker", (Part("box", (0.02, 0.02, 0.02), material="marker"),),
              {"marker": Texture("checker", (0.02, 0.02, 0.02), (0.97, 0.97, 0.97), mark="edge",
                                 markrgb=(0.02, 0.02, 0.02))},
              mass=0.05, half_height=0.02),
    TrashSpec("sponge", (Part("box", (0.045, 0.03, 0.011), (0.0, 0.0, -0.004), material="foam"),
                         Part("box", (0.045, 0.03, 0.004), (0.0, 0.0, 0.011), material="scrub")),
              {"foam": Texture("flat", (0.95, 0.82, 0.15), (0.95, 0.82, 0.15), mark="random",
                               markrgb=(0.7, 0.55, 0.05), random=0.25),
               "scrub": Texture("flat", (0.1, 0.5, 0.2), (0.1, 0.5, 0.2), mark="random",
                                markrgb=(0.05, 0.3, 0.1), random=0.4)},
              mass=0.02, half_height=0.015),
    TrashSpec("paper_ball", (Part("sphere", (0.022,), material="paper"),),
              {"paper": Texture("flat", (0.93, 0.93, 0.9), (0.93, 0.93, 0.9), mark="random",
                                markrgb=(0.55, 0.55, 0.6), random=0.3)},
              mass=0.01, half_height=0.022, rolling=True),
    TrashSpec("bottle_cap", (Part("cylinder", (0.016, 0.007), material="cap"),),
              {"cap": Texture("flat", (0.85, 0.08, 0.08), (0.85, 0.08, 0.08), mark="edge",
                              markrgb=(1.0, 1.0, 1.0))},
              mass=0.005, half_height=0.007),
    TrashSpec("cardboard", (Part("box", (0.035, 0.025, 0.0125), material="cardboard"),),
              {"cardboard": Texture("flat", (0.6, 0.42, 0.25), (0.6, 0.42, 0.25), mark="random",
                                    markrgb=(0.4, 0.27, 0.15), random=0.15)},
              mass=0.03, half_height=0.0125),
)}


def trash_spec(name: str) -> TrashSpec:
    try:
        return OBJECTS[name]
    except KeyError:
        raise ValueError(f"unknown object {name!r}; known objects: {', '.join(OBJECTS)}") from None


class Trash:
    """The MJCF fragment of one trash object; its free joint is added by the world on attachment."""

    def __init__(self, spec: TrashSpec):
        self.spec = spec
        self.mjcf_model = mjcf.RootElement(model=spec.name)
        assets = self.mjcf_model.asset
        for mat, tex in spec.textures.items():
            kind = "cube" if any(p.type == "box" and p.material == mat for p in spec.parts) else "2d"
            texture = assets.add("texture", name=mat, type=kind, builtin=tex.builtin, rgb1=tex.rgb1,
                                 rgb2=tex.rgb2, mark=tex.mark, markrgb=tex.markrgb, random=tex.random,
                                 width=tex.size, height=tex.size)
            assets.add("material", name=mat, texture=texture, specular=0.1, shininess=0.1)
        self.body = self.mjcf_model.worldbody.add("body", name="object")
        volume = sum(_volume(p) for p in spec.parts)
        for i, part in enumerate(spec.parts):
            geom = self.body.add("geom", name=f"part{i}", type=part.type, size=part.size, pos=part.pos,
                                 material=part.material or None, mass=spec.mass * _volume(part) / volume,
                                 friction=[0.5, 0.005, 0.0001], solref=[0.005, 1.0])
            if spec.rolling:
                geom.condim, geom.friction = 6, [0.5, 0.01, 0.002]


def _volume(p: Part) -> float:
    if p.type == "box":
        return 8 * p.size[0] * p.size[1] * p.size[2]
    if p.type == "sphere":
        return 4.18879 * p.size[0] ** 3
    return 6.28319 * p.size[0] ** 2 * p.size[1]
