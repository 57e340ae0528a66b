"""`lwr dataset generate`: the teacher sweeping in the simulator, recorded in the thesis' layout
(or in the compact format, perception/dataset.py).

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

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from perception.dataset import FORMATS, MANIFEST, N_COLUMNS, MotionWriter, read_motion
from perception.effects_track import EffectsTrack
from perception.motion_video import coding_options
from perception.outputs import prepare_folder
from perception.preprocess import cover_as_dict

from ..config import SweepConfig
from ..episode import DEFAULT_TEACHER, Stack, require_policy_files
from ..episode.task import sample_relative
from ..events import Disturbance
from ..world.scenery import SceneOptions, Scenery
from ..world.trash import trash_spec
from .backends import LOCAL, Backend
from .evaluation import episode_pushes, push_bounds
from .jsonl_results import EPISODES, RecordWriter, read_records
from .kill_switch import maybe_kill
from .parallel import WorkerLost
from .run_settings import digest, episode_settings, scene_settings
from .shards import WHOLE, Shard, check_share

DATASET_POLICY = "teacher"
# everything a generation writes into its folder: the manifest, motions, unfinished motions
OUTPUTS = (MANIFEST, "motion_*", ".motion_*.partial", EPISODES)


class MotionRecorder:
    """The loop's recorder protocol (frame, then row, per camera tick) onto a MotionWriter."""

    wants_frames = True

    def __init__(self, writer: MotionWriter, world, backgrounds: bool = False):
        self.writer, self.world, self.backgrounds = writer, world, backgrounds
        self.trash_pixels: list[list[float]] = []
        self.calibrated_pixels: list[list[float]] = []   # where the calibrated camera would see it
        self._calibrated = world.camera.calibrated()
        self._image = self._background = None
        self._exposures: tuple = ()

    def frame(self, image: np.ndarray, marks=()) -> None:
        self._image, self._exposures = image, (self.world.exposure,)
        self._background = self.world.render(with_trash=False) if self.backgrounds else None
        if self._background is not None:
            self._exposures += (self.world.exposure,)
        trash = self.world.trash_position()
        self.trash_pixels.append(self.world.project(trash).tolist())
        self.calibrated_pixels.append(self._calibrated.project(trash).tolist())

    def row(self, values) -> None:
        if self._image is not None:
            self.writer.add(self._image, values[:N_COLUMNS], background=self._background, exposures=self._exposures)
            self._image = None


def effects_track(world) -> EffectsTrack | None:
    """The recipe of a compact motion's image effects (perception/effects_track.py); None without effects."""
    effects = world.scenery.effects
    shape = (world.camera.height, world.camera.width, 3)
    return None if effects.identity else EffectsTrack(effects, world.noise_seed, shape)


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
    format: str = "png"
    crf: int = 0


def _record_motion(stack: Stack, job: MotionJob) -> dict:
    name = motion_name(job.index)
    if (Path(job.out) / name).is_dir():
        return {"motion": name, "skipped": True}
    maybe_kill(job.index)
    world = stack.world(job.object_name, job.scenery)
    writer = MotionWriter(job.out, name, format=job.format, crf=job.crf, fps=stack.config.camera_fps,
                          effects=effects_track(world) if (job.format, job.crf) == ("compact", 0) else None)
    recorder = MotionRecorder(writer, world, job.backgrounds)
    try:
        summary = stack.run(DATASET_POLICY, job.object_name, job.start, recorder=recorder, scenery=job.scenery,
                            disturbances=job.disturbances, push_style=job.push_style)
    except BaseException:
        writer.abort()
        raise
    config = stack.config
    distance = stack.layout.dustpan_distance(summary["trash_final"])
    moved = {"trash_pixels_calibrated": recorder.calibrated_pixels} if world.camera != world.camera.calibrated() else {}
    pushes = {"disturbances": summary["disturbances"], "push_style": job.push_style,
              "pushes_skipped": summary["pushes_skipped"]} if job.disturbances else {}
    writer.close({
        "object": job.object_name, "seed": job.seed, "index": job.index, "policy": DATASET_POLICY,
        "trash_start": [float(v) for v in job.start], "success": summary["success"], **pushes,
        "final_distance_m": distance, "stop_reason": summary["stop_reason"],
        "camera": world.camera.as_dict(), "camera_fps": config.camera_fps, "control_dt": config.control_dt,
        "dmp": {"K": config.dmp_K, "tau": config.dmp_tau, "alpha": config.dmp_alpha},
        "home": list(stack.layout.home), "goal": list(stack.layout.goal),
        "trash_pixels": recorder.trash_pixels, "backgrounds": job.backgrounds,
        "scenery": world.scenery.as_dict(), "cover": cover_as_dict(world.base_marker.cover(world.camera)), **moved,
    })
    return {"motion": name, "skipped": False, "success": summary["success"], "frames": writer.count,
            "final_distance_m": distance, "stop_reason": summary["stop_reason"]}


def motion_objects(objects: Sequence[str], motions: int, rng: np.random.Generator) -> list[str]:
    """The object of each motion: `objects` cycled to `motions` entries, then shuffled by `rng`."""
    cycled = [objects[i % len(objects)] for i in range(motions)]
    return [cycled[i] for i in rng.permutation(motions)]


def dataset_settings(motions: int, objects: Sequence[str], seed: int, region: str, backgrounds: bool,
                     config: SweepConfig, teacher_path, scene: SceneOptions = SceneOptions(),
                     disturb_rate: float = 0.0, push_style: str = "teleport", crf: int = 0) -> dict:
    """What defines a generated dataset (its dataset.json): the options (the scene's too, with the
    table texture file's digest; the pushes' and a lossy coding's where there are any, so a dataset
    made before they were recorded stays resumable), the teacher file's digest and the episode settings that shape the
    frames and rows; not the workers, the backend or the shard, which change no motion."""
    pushes = {"disturb_rate": disturb_rate, "push_style": push_style} if disturb_rate else {}
    lossy = {"crf": crf} if crf else {}   # lossless motions of either format hold the same frames
    # every motion is recorded with its frames read at once, whatever the config's pipelining
    episode = {k: v for k, v in episode_settings(config).items() if k != "pipelined_frames"}
    return {"motions": motions, "objects": list(objects), "seed": seed, "region": region, "backgrounds": backgrounds,
            "teacher_sha256": digest(teacher_path), "episode": episode, "scene": scene_settings(scene), **pushes,
            **push_bounds(region, disturb_rate), **lossy}


def generate(out: str | Path, motions: int, objects: str | Sequence[str], seed: int, region: str = "inside",
             backgrounds: bool = False, config: SweepConfig = SweepConfig(video=False), workers: int = 2,
             teacher_path=DEFAULT_TEACHER, progress=None, overwrite: bool = False,
             scene: SceneOptions = SceneOptions(), disturb_rate: float = 0.0, push_style: str = "teleport",
             shard: Shard = WHOLE, backend: Backend = LOCAL, format: str = "png", crf: int = 0) -> dict:
    """Record `motions` teacher episodes with starts (and, for several objects, objects) drawn from `seed`,
    in the scenes of `scene` (one per motion for its seed None), with `disturb_rate` pushes a second
    made by `push_style` as in `lwr eval` (evaluation.draw_pushes: the teacher follows the pushed
    trash, so the rows' forcing terms are those of its new place); `overwrite` removes a dataset of
    other settings from `out` first (else it is refused). `shard`: only its share of the motions
    (tools/shards.py); `backend`: where they run. Each motion's line goes to out/episodes.jsonl as
    it ends (tools/jsonl_results.py); a motion whose workers died gets a worker_died line and no
    folder, so the next run records it. `format`: the motions' frames as PNG files or, "compact", as
    videos at `crf` (perception/dataset.py); not a setting of the dataset (dataset.json), since a
    lossless compact motion holds the frames a PNG one does, and a dataset may mix the two; a lossy
    `crf` is one."""
    if format not in FORMATS:
        raise ValueError(f"--format: unknown format {format!r}; known: {', '.join(FORMATS)}")
    coding_options(crf)
    if motions < 1:
        raise ValueError(f"--motions must be at least 1, got {motions}")
    objects = [objects] if isinstance(objects, str) else list(objects)
    if not objects or len(set(objects)) != len(objects):
        raise ValueError(f"--objects: give one or more distinct object names, got {objects}")
    for name in objects:
        trash_spec(name)
    require_policy_files(DATASET_POLICY, teacher_path, None, config)
    out = Path(out)
    check_share(shard, motions, "motions")
    prepare_folder(out, OUTPUTS, overwrite, "dataset", MANIFEST,
                   dataset_settings(motions, objects, seed, region, backgrounds, config, teacher_path, scene,
                                    disturb_rate, push_style, crf))
    jobs, chosen = _motion_jobs(out, motions, objects, seed, region, backgrounds, config.scene, scene,
                                disturb_rate, push_style)
    jobs = [replace(job, format=format, crf=crf) for job in jobs if shard.holds(job.index)]
    lines = read_records(out / EPISODES, range(motions))
    todo = [job for job in jobs if job.index not in lines or not (out / motion_name(job.index)).is_dir()]
    # each frame and its data row are of one instant, and the backgrounds are rendered between frames
    config = replace(config, pipelined_frames=False)
    results = _written(backend.stream(_record_motion, todo, config, workers, teacher_path, None), todo, out, progress)
    made = [r for r in results if isinstance(r, dict) and not r["skipped"]]
    died = sum(isinstance(r, WorkerLost) for r in results)
    return {"out": str(out), "motions": motions, "shard": str(shard), "recorded": len(made),
            "kept": len(jobs) - len(made) - died, "worker_died": died, "successful": sum(r["success"] for r in made),
            "frames": sum(r["frames"] for r in made), "objects": {name: chosen.count(name) for name in objects}}


def _motion_jobs(out: Path, motions: int, objects: list[str], seed: int, region: str, backgrounds: bool,
                 layout, scene: SceneOptions, disturb_rate: float, push_style: str) -> tuple[list[MotionJob], list]:
    """Every motion's job (from the seed alone; the folder absolute, for workers elsewhere), and the
    object of each."""
    rng = np.random.default_rng(seed)
    relative = [sample_relative(rng, region) for _ in range(motions)]
    chosen = motion_objects(objects, motions, rng)
    jobs = [MotionJob(str(out.resolve()), i, tuple(map(float, layout.region_point(*ab))), chosen[i], seed, backgrounds,
                      scene.scenery(layout, seed, i), episode_pushes(seed, i, disturb_rate, ab, layout), push_style)
            for i, ab in enumerate(relative)]
    return jobs, chosen


def _written(stream, todo: list[MotionJob], out: Path, progress) -> list:
    """The stream's results, each motion's line written to out/episodes.jsonl as it comes."""
    results, writer = [], RecordWriter(out / EPISODES)
    if progress:
        progress(0, len(todo))
    try:
        for position, result in stream:
            writer.write(_line_of(todo[position], result, out))
            results.append(result)
            if progress:
                progress(len(results), len(todo))
    finally:
        writer.close()
    return results


def _line_of(job: MotionJob, result, out: Path) -> dict:
    """A motion's episodes.jsonl line: from its result, from its motion.json where it was complete
    already, or worker_died."""
    head = {"index": job.index, "seed": job.seed, "motion": motion_name(job.index), "object": job.object_name}
    if isinstance(result, WorkerLost):
        return {**head, "success": False, "final_distance_m": None, "stop_reason": "worker_died",
                "worker_died": True, "worker_error": result.message, "frames": 0}
    if result["skipped"]:
        motion = read_motion(out / head["motion"], check_images=False)
        result = {"frames": len(motion), **{k: motion.sidecar.get(k) for k in ("success", "final_distance_m",
                                                                                  "stop_reason")}}
    return {**head, **{k: result[k] for k in ("success", "final_distance_m", "stop_reason", "frames")}}
