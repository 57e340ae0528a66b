"""Frames for the sort task's object detector (perception/detector.py), labelled from the physics.

The frames are those the detector will see: the network's square of the camera frame, rendered on
its own (world/camera.network_crop) and made the network's view (covered, resized), taken during
sort episodes of the teacher at the true positions (the arm in view, objects pushed, carried along
and lying in the pans), with a person's pushes (random_push.py) so that objects also lie where no
start is drawn, and some objects upside down from the start (UPSIDE_DOWN). Each kept frame is
labelled, for every object kind of the configuration, with its image position (the calibrated
camera's projection of its centre, normalized as perception/coords.py) and whether it is in view
(on the table or in a pan, inside the square): a kind not on the table is absent. The camera is not pipelined here, so a frame shows the state its labels are read from.

The first half of the episodes (rounded up) have 2 objects, the rest 3 (PER_EPISODE), drawn from
the seed (episodes.py), so the same seed gives the same frames.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from perception.coords import to_normalized
from perception.preprocess import crop_view

from ..config import SweepConfig
from ..episode.stepper import Episode, Hook
from ..tools.parallel import WorkerDied, WorkerLost, stream_on_stacks
from ..world.camera import network_crop
from ..world.scenery import SceneOptions
from ..world.sort_world import OFF_TABLE
from .episodes import draw_episodes
from .random_push import RandomPush, draw_sort_pushes
from .runner import check_sort_scene, run_sort

DISTURB_RATE = 0.3  # pushes per second while the frames are taken: objects away from the drawn starts
PER_EPISODE = (2, 3)  # 4 do not fit in the start region at min_spacing (episodes.py draw_starts)
# the share of objects that start upside down: the blade's knocks turn objects over, and a detector
# that had seen every sponge green side up missed one turned yellow side up, in plain view, so it
# was left on the table or carried into the wrong pan (docs/model_card_sort_detector.md)
UPSIDE_DOWN = 0.3


class UpsideDown(Hook):
    """Turns the objects `which` (indices) over as the episode begins."""

    def __init__(self, which):
        self.which = tuple(which)

    def initialize_episode(self, episode: Episode) -> None:
        for index in self.which:
            episode.world.turn_over(index)


class LabelledFrames(Hook):
    """Keeps every `every`-th camera frame as the detector's view with its labels (see the module)."""

    def __init__(self, kinds, input_size: int, every: int):
        self.kinds, self.size, self.every = tuple(kinds), int(input_size), int(every)
        self.wants_crop = network_crop(self.size)
        self.views, self.positions, self.present = [], [], []
        self._frames = 0

    def initialize_episode(self, episode: Episode) -> None:
        self.cover = episode.world.base_marker.cover(episode.world.camera)  # of the calibrated camera

    def after_frame(self, episode: Episode, frame, percept) -> None:
        self._frames += 1
        if frame.crop is None or (self._frames - 1) % self.every:
            return
        world = episode.world
        uv = to_normalized(world.project(world.object_positions()))
        positions = np.zeros((len(self.kinds), 2), dtype=np.float32)
        present = np.zeros(len(self.kinds), dtype=bool)
        for i, name in enumerate(world.object_names):
            k = self.kinds.index(name)
            positions[k] = uv[i]
            present[k] = world.object_place(i) != OFF_TABLE and bool(np.all(np.abs(uv[i]) < 1.0))
        self.views.append(crop_view(frame.crop, self.size, self.cover))
        self.positions.append(positions)
        self.present.append(present)

    def arrays(self) -> dict:
        return {"views": np.stack(self.views), "positions": np.stack(self.positions),
                "present": np.stack(self.present)}


def _record(stack, job) -> dict:
    index, names, starts, pushes, upturned, kinds, size, every, scenery = job
    frames = LabelledFrames(kinds, size, every)
    run_sort(stack, names, starts, policy="teacher", hooks=[UpsideDown(upturned), frames], scenery=scenery,
             person=RandomPush(pushes, names, stack.config.sort.min_spacing, stack.config.control_dt))
    return {**frames.arrays(), "episode": np.full(len(frames.views), index, dtype=np.int32),
            "cover": frames.cover}


def draw_upside_down(seed: int, index: int, n_objects: int) -> tuple[int, ...]:
    """The objects of episode `index` that start upside down, each with chance UPSIDE_DOWN, from a
    stream of its own ([seed, index, 2]: the pushes' is [seed, index, 1])."""
    draws = np.random.default_rng([seed, index, 2]).uniform(size=n_objects)
    return tuple(int(i) for i in np.nonzero(draws < UPSIDE_DOWN)[0])


def detector_frames(episodes: int, seed: int, input_size: int = 96, every: int = 3, workers: int = 2,
                    config: SweepConfig = SweepConfig(), progress=None, scene: SceneOptions = SceneOptions()) -> dict:
    """Views (N, S, S, 3) uint8, positions (N, K, 2) float32, present (N, K) bool and the episode of
    each frame (N,), from `episodes` teacher sort episodes, each in the scenery `scene` gives it
    (seed None: one per episode, from `seed`); `kinds` (K,) names the maps, `cover` is the base
    marker's rectangle the views were covered with (preprocess.Cover)."""
    if episodes < 1 or every < 1:
        raise ValueError(f"--episodes and --every must be at least 1, got {episodes} and {every}")
    check_sort_scene(scene)
    config = replace(config, video=False, pipelined_frames=False)
    kinds = config.sort.members
    jobs = []
    for n in PER_EPISODE:
        drawn = draw_episodes(-(-episodes // len(PER_EPISODE)), seed * len(PER_EPISODE) + n, config.sort, kinds, n)
        jobs += [(len(jobs) + i, names, starts, draw_sort_pushes(seed, len(jobs) + i, DISTURB_RATE, n),
                  draw_upside_down(seed, len(jobs) + i, n)) for i, (names, starts) in enumerate(drawn)]
    jobs = [(*job, kinds, input_size, every, scene.scenery(config.scene, seed, job[0])) for job in jobs[:episodes]]
    parts = {}
    for k, (position, result) in enumerate(stream_on_stacks(_record, jobs, config, workers), 1):
        if isinstance(result, WorkerLost):
            # frames with an episode missing are not the set asked for: one line, exit 1 (cli/__init__.py)
            raise WorkerDied(f"detector frames, episode {position}: its worker died ({result.message})")
        parts[position] = result
        if progress:
            progress(k, len(jobs))
    ordered = [parts[i] for i in sorted(parts)]
    out = {key: np.concatenate([p[key] for p in ordered]) for key in ("views", "positions", "present", "episode")}
    return {**out, "kinds": np.array(kinds), "cover": ordered[0]["cover"]}
