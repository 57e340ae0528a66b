"""`cnn` for --task sort: the sort teacher driven by what the camera sees.

At every camera frame the object detector (perception/detector.py: one reduced map per object kind,
with presence) gives each kind's image position, confidence and probability of being in view. A kind
is seen in a frame when both pass their gates (PRESENT, CONFIDENT); its place on the table is where
the calibrated camera's ray through that position meets the plane of the kind's centre (its resting
height on the table). What the task plans with (`objects_on_table`) is every kind seen within the
last FORGET frames, or within REMEMBER frames if it was last seen STEADY frames in a row, whose
place lies on the table and in no pan (nor IN_PAN past its walls), of the class the configuration
gives that kind: the arm at a pan hides objects behind it for seconds, just when the next object is
chosen, while a stray detection lasts a frame or two. Two kinds held within SAME_PLACE of each other
are one object seen as two (a map that fired on another kind's object): the one seen last is kept.
The object just swept, and every object last seen where its push's blade passed (planner.in_path),
counts only once seen since that push ended: pushed towards a pan away from the camera, it is hidden
behind the blade, and its place from before is stale (an object carried along into the pan, held at
its old place for REMEMBER frames, was swept again: the blade pressed into the full pan,
following-error stops). The next object, the push aside and each sweep's goal are chosen from these
(task.py), and each sweep's forcing terms are the sort teacher's (teacher.py) for the swept object's
perceived place, planned anew when it moves while the blade is on its way, as the oracle's plan
follows the truth.

The watchdog: while the plan follows the object (the approach), a frame is no answer once that
object has gone unseen for LOST frames (2 s: behind the arm leaving a pan), counted from its
last sighting or the sweep's start, whichever is later; the perception then
ages and the gate's watchdog stops the arm after its timeout. Past the approach the forcing no longer
depends on what is seen, and every perceived frame is an answer.

The physics' objects are matched to the kinds only for the account: the swept object of the summary
is the one nearest the perceived place (`world_index`); nothing the arm does depends on it.
"""
from __future__ import annotations

import numpy as np

from perception.coords import from_normalized, to_normalized
from perception.detection import DetectorPredictor

from ..policies import Observation, Percept
from ..policies.demonstrator import DemoTiming, via_point_to
from ..world.camera import Camera, network_crop
from ..world.layout import Layout
from ..world.trash import trash_spec
from .config import SortConfig, pan_layout
from .planner import OnTable, in_path
from .teacher import SortTeacher, SortTeacherForcing

PRESENT = 0.5     # the probability of being in view a detection needs
CONFIDENT = 0.3   # its window's share of the map's mass
FORGET = 30       # frames (1 s at 30 Hz) a kind not seen keeps its last place
STEADY = 10       # frames in a row: a kind seen so steadily is no stray detection, and keeps its place
REMEMBER = 150    # frames (5 s): for so long, as the arm at a pan hides objects behind it for seconds,
                  # at the very moment the next object is chosen
SAME_PLACE = 0.03  # m: two kinds seen closer than this are one object seen twice (no two fit there)
IN_PAN = 0.02     # m past a pan's back and side walls a place still counts as in it: an object lying in a
                  # pan rests higher than on the table (against a wall, on another object), so the ray
                  # through it meets the plane of its resting height beyond it (a marker in the back of
                  # its pan, seen 1 mm behind the inner back wall, was swept again: a following-error stop)
LOST = 60         # frames (2 s) the object being approached may go unseen (behind the arm, which hides it
                  # for up to 1.5 s as it leaves a pan): it must be seen again before the blade comes down
                  # behind it (from 0.75 of the 3 s approach, task.py LIFT_DOWN)


class SortCameraForcing(SortTeacherForcing):
    name = "cnn"
    uses_camera = True

    def __init__(self, teacher: SortTeacher, sort: SortConfig, detector: DetectorPredictor, layout: Layout,
                 camera: Camera = Camera()):
        super().__init__(teacher, sort)
        self.detector, self.layout, self.camera = detector, layout, camera.calibrated()
        self.crop = network_crop(detector.input_size)
        self.pans = [pan_layout(layout, c) for c in sort.classes]
        sort.check_kinds(detector.kinds, "the detector's")
        self.kinds = detector.kinds
        self.places: dict[int, tuple] = {}        # kind -> (x, y), frames since seen, frames in a row seen then
        self.seen_uv: dict[int, np.ndarray] = {}  # kind -> pixel (u, v) in the last frame
        self._following, self._unseen, self._push_end, self._frames = True, 0, None, 0

    def perceive(self, image: np.ndarray) -> Percept | None:
        for key, (xy, age, streak) in list(self.places.items()):
            if age + 1 > REMEMBER:
                del self.places[key]
            else:
                self.places[key] = (xy, age + 1, streak)
        self.seen_uv, self._frames = {}, self._frames + 1
        for key, d in enumerate(self.detector.detect_crop(image)):
            if d.present < PRESENT or d.confidence < CONFIDENT:
                continue
            self.seen_uv[key] = from_normalized(d.position)
            streak = self.places[key][2] + 1 if key in self.places and self.places[key][1] == 1 else 1
            xy = self.camera.table_point(self.seen_uv[key], trash_spec(d.kind).half_height)
            self.places[key] = (xy, 0, streak)
        self._unseen = 0 if self.tracked in self.seen_uv else self._unseen + 1
        if self._following and self._unseen > LOST:
            return None  # the plan follows an object not seen for LOST frames: no answer
        uv = self.seen_uv.get(self.tracked, np.full(2, np.nan))
        return Percept(to_normalized(uv), 1.0 if self.tracked in self.seen_uv else 0.0)

    def look(self, episode) -> None:
        """Before the first sweep: a frame of the scene as it stands."""
        self.perceive(episode.camera.still(0.0, episode.world.trash_position()).crop)

    def begin_sweep(self, start, key, trash_xy, goal, t0: float, timing: DemoTiming = DemoTiming(),
                    **how) -> np.ndarray:
        self._unseen = 0  # frames the object being swept has gone unseen since this sweep began
        self._push_end = None  # the frame its push ended at
        return super().begin_sweep(start, key, trash_xy, goal, t0, timing, **how)

    def forcing(self, obs: Observation) -> np.ndarray:
        self._following = not self.moving and obs.t - self._t0 < self._timing.approach
        if not self.moving and obs.t - self._t0 >= self._timing.approach + self._timing.push \
                and self._push_end is None:
            self._push_end = self._frames
        return super().forcing(obs)

    def objects_on_table(self, world) -> list[tuple[int, tuple, str, float]]:
        """(key, (x, y), class, footprint radius) of every kind held on the table (see the module);
        of two kinds within SAME_PLACE of each other, one object seen as two, the one seen last (then
        the steadier) is kept."""
        kept = []
        for key, (xy, age, streak) in sorted(self.places.items(), key=lambda item: (item[1][1], -item[1][2])):
            held = age <= FORGET or streak >= STEADY  # an object seen steadily is remembered for longer
            # the object just pushed, or one in its push's way, is not where it was seen before that
            # push ended (hidden behind the blade on its way): it counts again once seen
            stale = self._push_end is not None and self._frames - age < self._push_end
            if stale and (key == self.tracked or self._in_last_push(key, xy)):
                continue
            if (held and self.layout.on_table(*xy) and not any(pan.in_dustpan(*xy, IN_PAN) for pan in self.pans)
                    and all(np.hypot(*(xy - other)) >= SAME_PLACE for _, other in kept)):
                kept.append((key, xy))
        return [(key, (float(xy[0]), float(xy[1])), self.sort.class_of(self.kinds[key]).name,
                 trash_spec(self.kinds[key]).footprint_radius()) for key, xy in sorted(kept, key=lambda k: k[0])]

    def _in_last_push(self, key: int, xy) -> bool:
        """Whether the footprint of kind `key` at xy lies in the rectangle the blade swept on its last
        push (planner.in_path, no clearance): from behind the place last aimed at to the last goal."""
        goal = tuple(self._goal[:2])
        via, _ = via_point_to(goal, self._trash, self._timing.via_distance)
        obj = OnTable(key, tuple(xy), trash_spec(self.kinds[key]).footprint_radius(), goal)
        return in_path(obj, via, goal, clearance=0.0)

    def world_index(self, key: int, world) -> int:
        """The physics' object nearest the perceived place of kind `key` (for the account only)."""
        xy = self.places[key][0]
        return int(np.argmin(np.linalg.norm(world.object_positions()[:, :2] - xy, axis=1)))

    def marks(self, world) -> list[tuple[np.ndarray, str]]:
        """Full-frame pixel (u, v) and "kind class" of every kind seen in the last frame, for the video."""
        return [(uv, f"{self.kinds[key]} {self.sort.class_of(self.kinds[key]).name}")
                for key, uv in self.seen_uv.items()]

    def object_xy(self, obs: Observation) -> np.ndarray:
        place = self.places.get(self.tracked)
        return self._trash if place is None else place[0]
