"""`lwr dataset generate`: the teacher sweeping in the simulator, recorded in the thesis' layout.

With `backgrounds`, every frame is also rendered without the trash (for the thesis' augmentation:
a real object pasted onto the marker-less scene); it doubles the rendering and the disk.

Each motion is one teacher episode (the GMR teacher fed the trash's true position, as the thesis'
data came from the TP-DMP of Pervez & Lee), recorded at the camera rate: the 640x480 frame and one
data.txt row per frame, plus the sidecar with the camera and the trash's true pixel positions, so
labels need no marker detection. Motions already complete in the output folder are kept, so an
interrupted generation continues where it stopped.

DIR/dataset.json records the settings that define the dataset (`dataset_settings`); a generation
into a folder holding a dataset of other settings is refused before any work, naming the fields,
unless `overwrite` removes it first (perception.outputs). The number of motions is one of them: a
larger count is no extension, since with several objects the shuffle of the objects depends on it.

With several objects, each motion records one of them: the list repeated to the number of motions
(so every object gets the same count, give or take one) and shuffled with the seed, drawn after
the start positions, so a one-object dataset has the same starts as before.
"""
from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from perception.dataset import MANIFEST, N_COLUMNS, MotionWriter
from perception.outputs import prepare_folder
from perception.preprocess import cover_as_dict

from ..config import SweepConfig
from ..episode import DEFAULT_TEACHER, Stack
from ..episode.task import sample_relative
from ..events import Disturbance
from ..world.scenery import SceneOptions, Scenery
from ..world.trash import trash_spec
from .evaluation import episode_pushes
from .parallel import map_on_stacks

DATASET_POLICY = "teacher"
# everything a generation writes into its folder: the manifest, motions, unfinished motions
OUTPUTS = (MANIFEST, "motion_*", ".motion_*.partial")


class MotionRecorder:
    """The loop's recorder protocol (frame, then row, per camera tick) onto a MotionWriter."""

    wants_frames = True

    def __init__(self, writer: MotionWriter, world, backgrounds: bool = False):
        self.writer, self.world, self.backgrounds = writer, world, backgrounds
        self.trash_pixels: list[list[float]] = []
        self.calibrated_pixels: list[list[float]] = []   # where the calibrated camera would see it
        self._calibrated = world.camera.calibrated()
        self._image = self._background = None

    def frame(self, image: np.ndarray, marks=()) -> None:
        self._image = image
        self._background = self.world.render(with_trash=False) if self.backgrounds else None
        trash = self.world.trash_position()
        self.trash_pixels.append(self.world.project(trash).tolist())
        self.calibrated_pixels.append(self._calibrated.project(trash).tolist())

    def row(self, values) -> None:
        if self._image is not None:
            self.writer.add(self._image, values[:N_COLUMNS], background=self._background)
            self._image = None


def motion_name(index: int) -> str:
    return f"motion_{index:03d}"


@dataclass(frozen=True)
class MotionJob:
    out: str
    index: int
    start: tuple[float, float]
    object_name: str
    seed: int
    backgrounds: bool
    scenery: Scenery
    disturbances: tuple[Disturbance, ...] = ()
    push_style: str = "teleport"


def _record_motion(stack: Stack, job: MotionJob) -> dict:
    name = motion_name(job.index)
    if (Path(job.out) / name).is_dir():
        return {"motion": name, "skipped": True}
    world = stack.world(job.object_name, job.scenery)
    writer = MotionWriter(job.out, name)
    recorder = MotionRecorder(writer, world, job.backgrounds)
    try:
        summary = stack.run(DATASET_POLICY, job.object_name, job.start, recorder=recorder, scenery=job.scenery,
                            disturbances=job.disturbances, push_style=job.push_style)
    except BaseException:
        writer.abort()
        raise
    config = stack.config
    moved = {"trash_pixels_calibrated": recorder.calibrated_pixels} if world.camera != world.camera.calibrated() else {}
    pushes = {"disturbances": summary["disturbances"], "push_style": job.push_style,
              "pushes_skipped": summary["pushes_skipped"]} if job.disturbances else {}
    writer.close({
        "object": job.object_name, "seed": job.seed, "index": job.index, "policy": DATASET_POLICY,
        "trash_start": [float(v) for v in job.start], "success": summary["success"], **pushes,
        "camera": world.camera.as_dict(), "camera_fps": config.camera_fps, "control_dt": config.control_dt,
        "dmp": {"K": config.dmp_K, "tau": config.dmp_tau, "alpha": config.dmp_alpha},
        "home": list(stack.layout.home), "goal": list(stack.layout.goal),
        "trash_pixels": recorder.trash_pixels, "backgrounds": job.backgrounds,
        "scenery": world.scenery.as_dict(), "cover": cover_as_dict(world.base_marker.cover(world.camera)), **moved,
    })
    return {"motion": name, "skipped": False, "success": summary["success"], "frames": writer.count}


def motion_objects(objects: Sequence[str], motions: int, rng: np.random.Generator) -> list[str]:
    """The object of each motion: `objects` cycled to `motions` entries, then shuffled by `rng`."""
    cycled = [objects[i % len(objects)] for i in range(motions)]
    return [cycled[i] for i in rng.permutation(motions)]


def dataset_settings(motions: int, objects: Sequence[str], seed: int, region: str, backgrounds: bool,
                     config: SweepConfig, teacher_path, scene: SceneOptions = SceneOptions(),
                     disturb_rate: float = 0.0, push_style: str = "teleport") -> dict:
    """What defines a generated dataset (its dataset.json): the options (the scene's too, with the
    table texture file's digest; the pushes' where there are any, so a dataset made before they
    existed stays resumable), the teacher file's digest and the episode settings that shape the
    frames and rows."""
    episode = {k: v for k, v in asdict(config).items() if k not in ("video", "pipelined_frames")}
    scene_settings = scene.as_dict()
    if scene.table_texture is not None:
        scene_settings["table_texture_sha256"] = _digest(scene.table_texture)
    pushes = {"disturb_rate": disturb_rate, "push_style": push_style} if disturb_rate else {}
    return {"motions": motions, "objects": list(objects), "seed": seed, "region": region, "backgrounds": backgrounds,
            "teacher_sha256": _digest(teacher_path), "episode": episode, "scene": scene_settings, **pushes}


def _digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def generate(out: str | Path, motions: int, objects: str | Sequence[str], seed: int, region: str = "inside",
             backgrounds: bool = False, config: SweepConfig = SweepConfig(video=False), workers: int = 2,
             teacher_path=DEFAULT_TEACHER, progress=None, overwrite: bool = False,
             scene: SceneOptions = SceneOptions(), disturb_rate: float = 0.0, push_style: str = "teleport") -> dict:
    """Record `motions` teacher episodes with starts (and, for several objects, objects) drawn from `seed`,
    in the scenes of `scene` (one per motion for its seed None), with `disturb_rate` pushes a second
    made by `push_style` as in `lwr eval` (evaluation.draw_pushes: the teacher follows the pushed
    trash, so the rows' forcing terms are those of its new place); `overwrite` removes a dataset of
    other settings from `out` first (else it is refused)."""
    if motions < 1:
        raise ValueError(f"--motions must be at least 1, got {motions}")
    objects = [objects] if isinstance(objects, str) else list(objects)
    if not objects or len(set(objects)) != len(objects):
        raise ValueError(f"--objects: give one or more distinct object names, got {objects}")
    for name in objects:
        trash_spec(name)
    out = Path(out)
    prepare_folder(out, OUTPUTS, overwrite, "dataset", MANIFEST,
                   dataset_settings(motions, objects, seed, region, backgrounds, config, teacher_path, scene,
                                    disturb_rate, push_style))
    rng = np.random.default_rng(seed)
    layout = config.scene
    relative = [sample_relative(rng, region) for _ in range(motions)]
    chosen = motion_objects(objects, motions, rng)
    jobs = [MotionJob(str(out), i, tuple(map(float, layout.region_point(*ab))), chosen[i], seed, backgrounds,
                      scene.scenery(layout, seed, i), episode_pushes(seed, i, disturb_rate, ab, layout), push_style)
            for i, ab in enumerate(relative)]
    # each frame and its data row are of one instant, and the backgrounds are rendered between frames
    config = replace(config, pipelined_frames=False)
    results = map_on_stacks(_record_motion, jobs, config, workers=workers, teacher_path=teacher_path,
                            progress=progress)
    made = [r for r in results if not r["skipped"]]
    return {"out": str(out), "motions": motions, "recorded": len(made), "kept": motions - len(made),
            "successful": sum(r["success"] for r in made), "frames": sum(r["frames"] for r in made),
            "objects": {name: chosen.count(name) for name in objects}}
