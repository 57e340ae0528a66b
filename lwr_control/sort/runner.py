"""One sort episode on a Stack's IK, home pose and gate: what `lwr run --task sort` and `lwr eval
--task sort` drive. The episode lasts `time_per_object` per object; its policy is `cnn`, the sort
teacher driven by the object detector's view of the camera frame (camera_policy.py), or `teacher`,
the sort teacher at the true positions and classes (teacher.py)."""
from __future__ import annotations

from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from perception.coords import PIXELS_200_PER_UNIT, to_normalized
from perception.detection import load_detector
from perception.shipped import SHIPPED_DETECTOR

from ..config import SweepConfig
from ..episode.hooks import EXTRA_COLUMNS, Faults, Recording, at_ticks, mean_error
from ..episode.plots import plot_forcing
from ..episode.recorder import EpisodeRecorder
from ..episode.stack import Stack
from ..episode.stepper import Episode, Hook
from ..events import Disturbance
from ..world.scenery import SceneOptions, Scenery
from ..world.sort_world import SortWorld
from .config import pan_layout
from .episodes import check_objects, check_starts
from .task import SortTask, check_reach, home_configuration
from .camera_policy import SortCameraForcing
from .teacher import SortTeacher, SortTeacherForcing

SORT_POLICIES = ("cnn", "teacher")


class SortPushes(Hook):
    """A person moving objects at given times, unseen (teleport): `Disturbance.target` names the
    object, None the one being swept at that time."""

    def __init__(self, disturbances: tuple[Disturbance, ...], names, dt: float):
        self.disturbances, self.names = tuple(disturbances), tuple(names)
        for d in self.disturbances:
            if d.target is not None and d.target not in self.names:
                raise ValueError(f"--disturb {d.t:g}:{d.dx:g}:{d.dy:g}:{d.target}: {d.target!r} is not one of "
                                 f"the episode's objects ({', '.join(self.names)})")
        self._at = at_ticks(self.disturbances, dt)

    def before_step(self, episode: Episode, k: int) -> None:
        for d in self._at.get(k, ()):
            index = episode.world.target if d.target is None else self.names.index(d.target)
            episode.world.move_object(index, d.dx, d.dy)

    def summary(self, episode: Episode) -> dict:
        return {"disturbances": [[d.t, d.dx, d.dy, d.target] for d in self.disturbances], "push_style": "teleport",
                "pushes_skipped": 0}


class SortRecording(Recording):
    """The recording of a sort episode: each frame marks every object the policy sees on the table
    with its kind and class (`marks`: the camera policy's perception, the oracle's truth)."""

    def after_frame(self, episode: Episode, frame, percept) -> None:
        marks = episode.policy.marks(episode.world)
        self.recorder.frame(frame.image, [uv for uv, _ in marks], [label for _, label in marks])


class SortPerceptionScore(Hook):
    """How the camera policy saw the objects (camera_policy.py): per frame, each kind it saw that is
    on the table, its image position against the object's true one (pixels of a 200x200 frame, as
    the sweeping task's pixel_error); and how many times it saw a kind that is not there."""

    def initialize_episode(self, episode: Episode) -> None:
        self.errors, self.phantoms = [], 0

    def after_frame(self, episode: Episode, frame, percept) -> None:
        world, policy = episode.world, episode.policy
        for key, uv in getattr(policy, "seen_uv", {}).items():
            name = policy.kinds[key]
            if name not in world.object_names:
                self.phantoms += 1
                continue
            true = to_normalized(world.project(world.object_positions()[world.object_names.index(name)]))
            self.errors.append(np.abs(to_normalized(uv) - true))

    def summary(self, episode: Episode) -> dict:
        return {"pixel_error": mean_error(self.errors, PIXELS_200_PER_UNIT, ("horizontal", "vertical")),
                "phantom_detections": self.phantoms}


def check_sort_scene(scene: SceneOptions) -> None:
    """The scene options the sort task takes: every one but distractors, whose places keep off the
    sweeping task's path only, not off the sort task's pans and pushes."""
    if scene.distractors != 0:
        raise ValueError("--distractors is not there yet for --task sort (their places keep off the sweeping "
                         "task's path, not the sort task's)")


def check_sort_policy(policy: str) -> None:
    if policy not in SORT_POLICIES:
        raise ValueError(f"--policy {policy}: --task sort runs with --policy cnn (the object detector on the "
                         "camera frame) or teacher (the sort teacher at the true positions)")


def detector_path(weights=None) -> Path:
    """The detector's weights file: `weights`, or the shipped one."""
    return Path(SHIPPED_DETECTOR if weights is None else weights)


def sort_policy(policy: str, config: SweepConfig, layout, weights=None):
    """The sort task's policy by name; `weights`: the detector's (default: the shipped one). The
    camera policy assumes the calibrated camera (world/camera.py Camera)."""
    check_sort_policy(policy)
    teacher = SortTeacher(config)
    if policy == "teacher":
        return SortTeacherForcing(teacher, config.sort)
    return SortCameraForcing(teacher, config.sort, load_sort_detector(weights), layout)


def load_sort_detector(weights=None):
    """The detector of `weights` (detector_path), loaded once per process; a ValueError naming the file
    when it is missing or not a detector's."""
    return _detector(detector_path(weights))


@lru_cache(maxsize=4)
def _detector(path: Path):
    """The detector of a weights file, loaded and traced once per process (it keeps no state between
    frames): each episode of an evaluation's worker, and lwr run's check before its run, reuse it."""
    return load_detector(path)


def sort_config(config: SweepConfig, n_objects: int) -> SweepConfig:
    """The episode's configuration: `time_per_object` for each object."""
    return replace(config, duration=n_objects * config.sort.time_per_object)


def check_inputs(stack: Stack, names, starts, disturbances=(), option: str = "--trash-rel"
                 ) -> tuple[tuple, np.ndarray, SortPushes]:
    """The objects, their starts (given by `option`) and the pushes, checked (a ValueError names what
    is wrong), and every collection point and the start region within the arm's reach."""
    sort = stack.config.sort
    names = check_objects(sort, names)
    starts = check_starts(sort, stack.layout, names, starts, option)
    check_reach(stack.ik, stack.layout, sort)
    return names, starts, SortPushes(disturbances, names, stack.config.control_dt)


def run_sort(stack: Stack, names, starts, *, policy: str = "cnn", weights=None, out_dir: str | Path | None = None,
             progress=None, disturbances=(), faults=(), scenery: Scenery | None = None, meta: dict | None = None,
             realtime: bool = False, hooks=(), person: Hook | None = None) -> dict:
    """One sort episode of the objects `names` starting at `starts` (n, 2); with `out_dir`, its video,
    log, forcing plot and summary.json (`meta` joins the summary). `person`: the hook that makes the
    person's pushes instead of `disturbances` (random_push.RandomPush); `weights`: the detector's for
    --policy cnn. Bad input is a ValueError before anything is written."""
    check_sort_policy(policy)
    sort = stack.config.sort
    names, starts, pushes = check_inputs(stack, names, starts, disturbances)
    config = sort_config(stack.config, len(names))
    chosen = sort_policy(policy, config, stack.layout, weights)
    world = SortWorld(names, {c.name: pan_layout(stack.layout, c) for c in sort.classes}, stack.layout,
                      timestep=config.physics_dt, control_dt=config.control_dt, scenery=scenery or Scenery())
    recorder = None if out_dir is None else EpisodeRecorder(out_dir, EXTRA_COLUMNS, fps=config.camera_fps,
                                                            video=config.video)
    usual = [Faults(tuple(faults), config.control_dt), person or pushes, SortPerceptionScore(),
             *([SortRecording(recorder)] if recorder else [])]
    try:
        q_home = home_configuration(stack.ik, stack.layout, sort)
        episode = Episode(world, stack.ik, stack.arm_gate(q_home), chosen, config, q_home,
                          SortTask(sort, stack.layout, names, starts), [*usual, *hooks], realtime)
        summary = episode.run(progress)
    finally:
        stack.disarm_gate()
        world.close()
    summary["scenery"] = world.scenery.as_dict()
    summary.update(meta or {})
    if recorder is not None:
        recorder.close(summary)
        plot_forcing(Path(out_dir) / "log.csv", Path(out_dir) / "forcing.png", policy,
                     [d[:3] for d in summary["disturbances"]])
    return summary
