"""The room: floor, the table (its top is the plane z = 0 of the robot's base frame), lights, camera.

The table's look and the lights come from the scenery (world/scenery.py).

Lights cast no shadows and the shadow map is off: with Mesa's software renderer shadows cost
~8x the frame time (measured on these machines), and the camera model does not need them.
"""
from __future__ import annotations

import numpy as np
from dm_control import mjcf

from .camera import Camera, Crop
from .layout import Layout
from .scenery import FILE, TODAY, Scenery, TableLook
from .textures import load_image, make_texture, png_bytes

TABLE_THICKNESS = 0.04
TABLE_TOP_TO_FLOOR = 0.75
LIGHT_NAMES = ("key", "fill")


def build_arena(layout: Layout, camera: Camera, timestep: float, scenery: Scenery = Scenery()) -> mjcf.RootElement:
    """The room with the scenery's table look and lights, and `camera` (already moved by the scenery)."""
    root = mjcf.RootElement(model="sweeping")
    root.option.timestep = timestep
    root.option.integrator = "implicitfast"  # the PD actuators' damping is integrated implicitly
    # elliptic friction cones with a high impratio: with the default pyramidal cones, soft contacts
    # let pushed trash creep sideways along the blade (~8 cm over a 0.6 m push)
    root.option.cone = "elliptic"
    root.option.impratio = 10
    root.compiler.angle = "radian"
    root.visual.quality.shadowsize = 0
    root.visual.quality.offsamples = 0  # multisample resolve dominates software readPixels
    # room for the frame and a crop of it (up to the frame's height a side) side by side: both are
    # drawn, then read, at one camera tick (frames.py)
    getattr(root.visual, "global").offwidth = max(camera.width, 640) + camera.height
    getattr(root.visual, "global").offheight = max(camera.height, 480)
    root.visual.headlight.ambient = [scenery.ambient] * 3
    root.visual.headlight.diffuse = [scenery.headlight] * 3

    _table_material(root.asset, scenery.table, layout)

    world = root.worldbody
    for i, light in enumerate(scenery.lights):
        world.add("light", name=LIGHT_NAMES[i] if i < len(LIGHT_NAMES) else f"light{i}", pos=list(light.pos),
                  dir=list(light.dir), diffuse=light.diffuse, castshadow=False)
    world.add("geom", name="floor", type="plane", size=[3, 3, 0.1], pos=[0.4, 0, -TABLE_TOP_TO_FLOOR],
              rgba=[0.3, 0.31, 0.33, 1], contype=0, conaffinity=0)  # untextured: ~1 ms a frame less
    (x0, y0), (x1, y1) = layout.table_min, layout.table_max
    world.add("geom", name="table", type="box", material="tabletop",
              pos=[(x0 + x1) / 2, (y0 + y1) / 2, -TABLE_THICKNESS / 2],
              size=[(x1 - x0) / 2, (y1 - y0) / 2, TABLE_THICKNESS / 2], friction=[0.5, 0.005, 0.0001])
    leg_h = TABLE_TOP_TO_FLOOR - TABLE_THICKNESS
    for i, (lx, ly) in enumerate([(x0 + 0.05, y0 + 0.05), (x0 + 0.05, y1 - 0.05), (x1 - 0.05, y0 + 0.05),
                                  (x1 - 0.05, y1 - 0.05)]):
        world.add("geom", name=f"leg{i}", type="box", pos=[lx, ly, -TABLE_THICKNESS - leg_h / 2],
                  size=[0.03, 0.03, leg_h / 2], rgba=[0.35, 0.3, 0.25, 1], contype=0, conaffinity=0)
    world.add("camera", **camera.mjcf_attributes())
    whole = Crop(0, 0, camera.height, camera.height)  # the crop camera's intrinsics are set per capture (sim.py)
    world.add("camera", **camera.crop_mjcf_attributes(whole, crop_camera_name(camera)))
    return root


def crop_camera_name(camera: Camera) -> str:
    return f"{camera.name}_crop"


def _table_material(assets, look: TableLook, layout: Layout) -> None:
    """The table top's material: the first releases' builtin texture, tiled, or an image stretched once over it."""
    if look.family == TODAY:
        assets.add("texture", name="tabletop", type="2d", builtin="flat", rgb1=[0.78, 0.74, 0.66],
                   rgb2=[0.78, 0.74, 0.66], mark="random", markrgb=[0.62, 0.58, 0.5], random=0.04,
                   width=128, height=128)
        assets.add("material", name="tabletop", texture="tabletop", texrepeat=[8, 8], specular=0.05)
        return
    if look.family == FILE:
        image = load_image(look.path)
    else:
        extent = max(np.subtract(layout.table_max, layout.table_min))
        image = make_texture(look.family, look.colour, look.scale, look.seed, extent=float(extent))
    assets.add("texture", name="tabletop", type="2d", file=mjcf.Asset(png_bytes(image), ".png"))
    assets.add("material", name="tabletop", texture="tabletop", texrepeat=[1, 1], specular=0.05)
