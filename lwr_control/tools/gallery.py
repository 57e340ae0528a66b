"""`lwr gallery make`: an object gallery (perception/gallery.py) rendered from the simulated objects.

Each crop is one render of one object at rest at a random place of the start region with a random
heading, under random lights, as the network's camera sees it: the right 480x480 square of the
640x480 frame at the camera's resolution (gallery.json's view_pixels 480), the alpha from the
difference with the same frame rendered without the object, its centre the projection of the
object's centre (where a recording's labels put it).

The lights (`lights`): "gallery", each of the scene's lights at 0.5x to 1.5x its intensity, tinted
from warm to cool and turned off its direction (each component of the unit direction moved by up to
0.3: about 13 degrees at the median, up to about 30), the headlight's ambient at 0.6x
to 1.4x; "scenes", each crop in a scene of its own drawn as `--scene-seed random` draws them
(world/scenery.py: table, lights, ambient), with the calibrated camera and no image effects, so the
crops are lit as the scenes they are pasted into. The arm stands at its zero pose, clear of the
start region in the camera's view.
"""
from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from perception.coords import CROP_LEFT, CROP_SIZE
from perception.gallery import GALLERY_JSON, cut_rgba, write_crop, write_manifest
from perception.imaging import Effects
from perception.outputs import remove_stale, replaced_at_end

from ..world.scenery import draw_scenery
from ..world.sim import SweepWorld
from ..world.trash import OBJECTS, trash_spec

PARTIAL = ".gallery.partial"
LIGHTS = ("gallery", "scenes")
WARM, COOL = np.array([1.0, 0.88, 0.75]), np.array([0.82, 0.9, 1.0])   # light tints, RGB
ATTEMPTS = 20   # draws per crop before giving up (an object hidden or cut by the view's edge)


class Lights:
    """The world's lights, drawn afresh around their built values."""

    def __init__(self, world: SweepWorld):
        self.model = world.physics.model
        self.diffuse, self.dir = self.model.light_diffuse.copy(), self.model.light_dir.copy()
        self.ambient = self.model.vis.headlight.ambient.copy()

    def draw(self, rng: np.random.Generator) -> None:
        n = len(self.diffuse)
        gain = rng.uniform(0.5, 1.5, size=(n, 1))
        tint = WARM + rng.uniform(0.0, 1.0, size=(n, 1)) * (COOL - WARM)
        self.model.light_diffuse[:] = np.clip(self.diffuse * gain * tint, 0.0, 1.0)
        turned = self.dir + rng.uniform(-0.3, 0.3, size=self.dir.shape)
        self.model.light_dir[:] = turned / np.linalg.norm(turned, axis=1, keepdims=True)
        self.model.vis.headlight.ambient[:] = self.ambient * rng.uniform(0.6, 1.4)


def render_crop(world: SweepWorld, lights: Lights | None, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """One random view of the world's object: (RGBA crop, centre) as perception.gallery.cut_rgba, or None;
    `lights` None: the world's own."""
    if lights is not None:
        lights.draw(rng)   # before the reset, whose forward pass turns the lights' world directions
    world.reset(np.zeros(7), world.layout.region_point(*rng.uniform(0.0, 1.0, size=2)), rng.uniform(0.0, 2 * np.pi))
    view = slice(CROP_LEFT, CROP_LEFT + CROP_SIZE)
    frame, background = world.render()[:, view], world.render(with_trash=False)[:, view]
    centre = world.project(world.trash_position()) - (CROP_LEFT, 0.0)
    return cut_rgba(frame, background, centre)


def make_gallery(out, objects: Sequence[str] = tuple(OBJECTS), per_object: int = 50, seed: int = 0,
                 overwrite: bool = False, progress: Callable[[int, int], None] | None = None,
                 lights: str = "gallery") -> dict:
    """Render `per_object` crops of each object into `out` (DIR/<object>/<k>.png, DIR/gallery.json).

    An object's draws come from the stream (seed, its index in trash.OBJECTS), so a gallery of fewer
    objects has the same crops of those it keeps. An earlier gallery in `out` is refused unless
    `overwrite`, and kept until the new one is complete: everything is written under
    DIR/.gallery.partial (one left by an interrupted run is removed) and moved into place at the end.
    Returns gallery.json's content.
    """
    objects = list(objects)
    for name in objects:
        trash_spec(name)
    if lights not in LIGHTS:
        raise ValueError(f"--lights: {lights!r} is none of {', '.join(LIGHTS)}")
    if not objects or len(set(objects)) != len(objects) or per_object < 1:
        raise ValueError(f"gallery: give distinct objects and a positive count, got {objects} x {per_object}")
    out = Path(out)
    earlier = replaced_at_end(out, [GALLERY_JSON, *OBJECTS], overwrite, "gallery")
    tmp = out / PARTIAL
    if tmp.exists():
        shutil.rmtree(tmp)
    centres, done = {}, 0
    if progress is not None:
        progress(0, per_object * len(objects))
    for name in objects:
        rng = np.random.default_rng([seed, list(OBJECTS).index(name)])
        for k, crop in enumerate(_crops(name, per_object, lights, rng)):
            write_crop(tmp / name / f"{k}.png", crop[0])
            centres[f"{name}/{k}.png"] = crop[1]
            done += 1
            if progress is not None:
                progress(done, per_object * len(objects))
    settings = {"objects": {name: per_object for name in objects}, "seed": seed, "lights": lights,
                "made_by": "lwr gallery make"}
    write_manifest(tmp, settings, centres)
    (out / GALLERY_JSON).unlink(missing_ok=True)   # first: a gallery half moved is no gallery to a reader
    for name in objects:
        if (out / name).is_dir():
            shutil.rmtree(out / name)
        os.replace(tmp / name, out / name)
    os.replace(tmp / GALLERY_JSON, out / GALLERY_JSON)
    shutil.rmtree(tmp)
    remove_stale([p for p in earlier if p.exists()], [out / name for name in objects + [GALLERY_JSON]])
    return {**settings, "view_pixels": CROP_SIZE, "out": str(out)}


def _crops(name: str, count: int, lights: str, rng: np.random.Generator):
    """`count` (RGBA crop, centre) of the object `name`, one world for all ("gallery") or one per crop."""
    world = None
    try:
        for _ in range(count):
            if world is None or lights == "scenes":
                if world is not None:
                    world.close()
                world = SweepWorld(name) if lights == "gallery" else _scene_world(name, rng)
                jitter = Lights(world) if lights == "gallery" else None
            crop = next((c for c in (render_crop(world, jitter, rng) for _ in range(ATTEMPTS)) if c is not None), None)
            if crop is None:
                raise RuntimeError(f"gallery: no clear view of {name} in {ATTEMPTS} draws")
            yield crop
    finally:
        if world is not None:
            world.close()


def _scene_world(name: str, rng: np.random.Generator) -> SweepWorld:
    """The object in a drawn scene (table, lights), seen by the calibrated camera without image effects."""
    scenery = draw_scenery(int(rng.integers(1, 2 ** 31)))
    return SweepWorld(name, scenery=replace(scenery, camera_offset=(0.0,) * 6, focal_scale=1.0, effects=Effects()))
