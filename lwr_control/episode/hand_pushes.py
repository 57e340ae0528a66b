"""`--push-style hand`: each push is made by a person's hand (world/hand.py) along a planned
path (hand_stroke.py), moving the trash through contact, and never touching the arm.

Clearance: before a push starts, the hand is posed along each of its paths in turn against the
arm as it stands (hand_stroke.plan_strokes: from either side of the table, with the hand's side,
fingertips or heel); the first path that keeps PLAN_CLEARANCE is made, and with none the push is
skipped. While the hand moves, its pose now and LOOKAHEAD_S ahead are checked every tick; within
ABORT_CLEARANCE it retreats at once, away from the arm's nearest point (the push is aborted,
unless its stroke was over and the hand was only leaving; `retreated_s` in its record says
when), and should the arm follow the retreating hand to VANISH_CLEARANCE, the hand is taken out
of the scene (parked) at once. So the hand never comes nearer the arm than about
VANISH_CLEARANCE (the arm moves well under a millimetre a tick); `hand_arm_min_distance_m` in the
summary is the closest it came (WATCH_M: that far or farther). A push due while another one runs
waits for it to end (`waited_s` in its record).
"""
from __future__ import annotations

import numpy as np

from ..events import Disturbance
from .hand_stroke import HandPath, outline_reach, plan_strokes, retreat
from .hooks import tick_of
from .stepper import Episode, Hook

PLAN_CLEARANCE = 0.08    # m between the arm and any pose along a path, for the push to start
ABORT_CLEARANCE = 0.05   # m: nearer than this, now or LOOKAHEAD_S ahead, the hand retreats
VANISH_CLEARANCE = 0.04  # m: nearer than this while it retreats, the hand leaves the scene at once
LOOKAHEAD_S = 0.1
PLAN_STEP_S = 0.02       # s between the poses checked along a planned path
WATCH_M = 0.1            # distances beyond this are not resolved (the closest one is recorded up to it)


class HandPushes(Hook):
    """The pushes of `disturbances` made by the hand; its summary says what became of each."""

    def __init__(self, disturbances: tuple[Disturbance, ...], dt: float):
        self.disturbances = tuple(disturbances)
        self.dt = dt

    def initialize_episode(self, episode: Episode) -> None:
        order = sorted(range(len(self.disturbances)), key=lambda i: self.disturbances[i].t)
        self.queue = [(tick_of(self.disturbances[i].t, self.dt), i) for i in order]  # (tick, index)
        self.records = [{"t": d.t, "dx": d.dx, "dy": d.dy, "outcome": "not reached"} for d in self.disturbances]
        self.path: HandPath | None = None
        self.retreating = False
        self.closest = WATCH_M
        episode.world.hand.park()

    def before_step(self, episode: Episode, k: int) -> None:
        if self.path is not None:
            self._drive(episode, k)
        if self.path is None and self.queue and self.queue[0][0] <= k:
            self._start(episode, k, *self.queue.pop(0))

    def _start(self, episode: Episode, k: int, due: int, i: int) -> None:
        world, d = episode.world, self.disturbances[i]
        record = self.records[i]
        record["waited_s"] = (k - due) * self.dt
        if d.dx == 0 and d.dy == 0:
            record.update(outcome="skipped", why="a push of length 0: no stroke to make")
            return
        trash = world.trash_position()
        R = world.physics.bind(world.trash.body).xmat.reshape(3, 3)
        reach = outline_reach(world.spec, float(np.arctan2(R[1, 0], R[0, 0])), (d.dx, d.dy))
        clearance = []
        for path in plan_strokes(trash[:2], (d.dx, d.dy), reach, world.layout):  # the first that clears the arm
            clearance.append(min(self._distance(world.hand, p, path.yaw, PLAN_CLEARANCE)
                                 for p in path.samples(PLAN_STEP_S)))
            if clearance[-1] >= PLAN_CLEARANCE:
                break
        else:
            world.hand.park()
            record.update(outcome="skipped", why=f"each of its {len(clearance)} paths passes within "
                                                 f"{max(clearance):.3f} m of the arm")
            return
        self.path, self.k0, self.retreating, self.record = path, k, False, record
        self.trash0 = trash[:2].copy()
        record.update(outcome="pushing", started_s=k * self.dt, side=path.side)
        self._drive(episode, k)

    def _drive(self, episode: Episode, k: int) -> None:
        world, hand, tau = episode.world, episode.world.hand, (k - self.k0) * self.dt
        if tau >= self.path.duration:
            self._finish(world)
            return
        ahead = self._distance(hand, self.path.at(tau + LOOKAHEAD_S), self.path.yaw, ABORT_CLEARANCE)
        nearest = np.zeros(6)
        now = self._distance(hand, self.path.at(tau), self.path.yaw, WATCH_M, nearest)
        self.closest = min(self.closest, now)
        if min(now, ahead) >= (VANISH_CLEARANCE if self.retreating else ABORT_CLEARANCE):
            return
        if self.retreating:  # the arm follows the retreating hand: the person takes it away
            self.record["why"] += f"; it followed the retreating hand to {min(now, ahead):.3f} m"
            self._finish(world)
            return
        made = tau >= self.path.stroke_end  # the arm came while the hand left: the push was made
        self.record.update(outcome="pushing" if made else "aborted", retreated_s=k * self.dt,
                           why=f"the arm came within {min(now, ahead):.3f} m")
        away = nearest[:2] - nearest[3:5]  # from the arm's nearest point to the hand's
        self.path = retreat(self.path.at(tau), self.path.yaw, away, world.layout, self.path.side)
        self.k0, self.retreating = k, True

    def _finish(self, world) -> None:
        world.hand.park()
        if self.record["outcome"] == "pushing":
            self.record["outcome"] = "pushed"
        self.record["moved"] = (world.trash_position()[:2] - self.trash0).tolist()
        self.path = None

    @staticmethod
    def _distance(hand, position, yaw: float, distmax: float, nearest=None) -> float:
        """The hand's distance from the arm posed at (position, yaw); the hand stays posed there."""
        hand.set_pose(position, yaw)
        return hand.arm_distance(distmax, nearest)

    def summary(self, episode: Episode) -> dict:
        """Each push's record: its outcome (pushed, skipped, aborted; "not reached": still waiting
        at the episode's end; "unfinished": the episode ended while the hand pushed) and why, when
        it started, waited and retreated, and how far the trash moved meanwhile (`moved`, m)."""
        for r in self.records:
            r["outcome"] = "unfinished" if r["outcome"] == "pushing" else r["outcome"]
        skipped = sum(r["outcome"] in ("skipped", "aborted", "not reached") for r in self.records)
        return {"disturbances": [[d.t, d.dx, d.dy] for d in self.disturbances], "push_style": "hand",
                "pushes": self.records, "pushes_skipped": skipped,
                "hand_arm_min_distance_m": self.closest if any("started_s" in r for r in self.records) else None}
