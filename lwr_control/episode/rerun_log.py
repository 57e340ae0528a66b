"""An episode as a Rerun recording (`lwr run --rerun FILE.rrd`): one .rrd to scrub through in the viewer.

On the timelines `sim_time` (s) and `tick` (control ticks), the recording holds:

- `arm/...`: the URDF's links (its cylinders, spheres and boxes, logged once by rerun's URDF
  loader, `rerun.urdf.UrdfTree`) and, every ARM_EVERY-th tick, one transform per joint
  (`arm/joints`) from the measured joint angles, so the viewer's arm moves as the simulated one
  did; `trash`: the trash's true position (the arm's base is the world's origin, sim.py);
- `camera/image`: each camera frame (JPEG) with `camera/image/predicted`, where the policy put the
  trash, and `camera/image/true`, where it was;
- `forcing/<term>/policy` and `forcing/<term>/teacher`: the forcing terms of x, y and yaw at
  each camera tick, the policy's beside the teacher's (hooks.TeacherComparison's);
- `gate/status`: a line each time the gate's status changes; `gate/stops`: a line when a
  controlled stop is taken and one at its standstill.

The frames and the gate's lines are logged as they come; the per-tick series (arm, trash,
forcing) are kept and sent as columns when the episode is over (a log call per joint and tick
cost 0.2 ms). rerun-sdk is the optional extra `viewer`, imported only here and only when a
recording is asked for. The file is written under a temporary name and renamed once complete.
"""
from __future__ import annotations

import os
import uuid
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from perception import from_normalized
from safety.records import OK

from ..robot import JOINT_NAMES, LWR_URDF
from .stepper import Episode, Hook, Tick

ARM_EVERY = 10           # control ticks between logged arm poses (50 Hz at 500 Hz control)
JPEG_QUALITY = 80        # the frames as JPEG: a 10-s episode's 300 raw 640x480 frames are 276 MB
TERMS = ("x", "y", "yaw")
EXTRA_HINT = "--rerun needs rerun-sdk, the optional extra 'viewer': pip install 'lwr-deep-dmp-sweep[viewer]'"


def import_rerun():
    """The rerun module; ValueError naming the extra when it is not installed."""
    try:
        import rerun
    except ImportError:
        raise ValueError(EXTRA_HINT) from None
    return rerun


def partial_path(path: Path) -> Path:
    """Where the recording is written until it is complete (perception.outputs.atomic_write's naming)."""
    return path.with_name(f".{path.stem}.partial{path.suffix}")


class RerunLog(Hook):
    """Logs an episode into a Rerun recording at `path`; `close()` completes it, `discard()` drops it."""

    wants_frames = True

    def __init__(self, path: str | Path, urdf: str | Path = LWR_URDF, arm_every: int = ARM_EVERY):
        self.rr = rr = import_rerun()
        self.path, self.arm_every = Path(path), arm_every
        self._tmp = partial_path(self.path)
        # a name-based id, not a random one: the same run gives the same recording
        self.rec = rr.RecordingStream("lwr_sweep", recording_id=uuid.uuid5(uuid.NAMESPACE_URL, f"lwr_sweep/{self.path.name}"))
        self.rec.set_log_time_enabled(False)   # the sim's clock is the only time that matters
        self.rec.set_log_tick_enabled(False)
        self.rec.save(self._tmp, default_blueprint=_blueprint(rr))
        tree = rr.urdf.UrdfTree.from_file_path(urdf, entity_path_prefix="arm")
        tree.log_to_recording(self.rec)
        self.joints = [tree.get_joint_by_name(name) for name in JOINT_NAMES]

    def initialize_episode(self, episode: Episode) -> None:
        self._status, self._latched, self._standstill = None, False, None
        self._dt = episode.config.control_dt
        # the per-tick series, sent as columns by close()
        self._arm_t, self._arm_q, self._trash, self._forcing_t, self._forcing = [], [], [], [], []

    def _at(self, t: float) -> None:
        self.rec.set_time("sim_time", duration=t)
        self.rec.set_time("tick", sequence=round(t / self._dt))

    def after_frame(self, episode: Episode, frame, percept) -> None:
        rr = self.rr
        self._at(frame.t)
        self.rec.log("camera/image", rr.Image(frame.image).compress(jpeg_quality=JPEG_QUALITY))
        self.rec.log("camera/image/true", rr.Points2D([episode.world.project(frame.trash)], radii=4,
                                                      colors=[(40, 200, 40)]))
        if percept is not None:
            self.rec.log("camera/image/predicted", rr.Points2D([from_normalized(percept.position)], radii=6,
                                                               colors=[(255, 40, 40)]))

    def after_step(self, episode: Episode, tick: Tick) -> None:
        if tick.k % self.arm_every == 0:
            self._arm_t.append(tick.t)
            self._arm_q.append(episode.world.q)   # measured after this tick's physics step
            self._trash.append(tick.trash)
        if tick.camera and tick.obs is not None:
            self._forcing_t.append(tick.t)
            self._forcing.append((*tick.F, *tick.F_reference))
        self._log_gate(episode, tick)

    def _send_series(self) -> None:
        """The arm's joint transforms, the trash and the forcing terms, each as columns on both timelines."""
        rr, n = self.rr, len(self._trash)
        arm = [("arm/joints", joint.compute_transform_columns([q[i] for q in self._arm_q], clamp=False))
               for i, joint in enumerate(self.joints)]
        arm.append(("trash", rr.Points3D.columns(positions=self._trash, radii=[0.02] * n, colors=[(230, 200, 30)] * n)))
        forcing = np.asarray(self._forcing).reshape(-1, 2, len(TERMS))   # policy, teacher
        terms = [(f"forcing/{term}/{who}", rr.Scalars.columns(scalars=forcing[:, j, i]))
                 for i, term in enumerate(TERMS) for j, who in enumerate(("policy", "teacher"))]
        for times, series in ((self._arm_t, arm), (self._forcing_t, terms)):
            if not times:
                continue
            index = [rr.TimeColumn("sim_time", duration=times),
                     rr.TimeColumn("tick", sequence=[round(t / self._dt) for t in times])]
            for entity, columns in series:
                self.rec.send_columns(entity, indexes=index, columns=columns)

    def _log_gate(self, episode: Episode, tick: Tick) -> None:
        """The status when it changes; a controlled stop when it is taken and at its standstill."""
        rr, cmd, gate = self.rr, tick.cmd, episode.gate
        stop = gate.last_stop
        if cmd.status == self._status and gate.latched == self._latched and stop is self._standstill:
            return
        self._at(tick.t)
        if cmd.status != self._status:
            level = rr.TextLogLevel.INFO if cmd.status == OK else rr.TextLogLevel.WARN
            reasons = f" ({', '.join(cmd.reasons)})" if cmd.reasons else ""
            self.rec.log("gate/status", rr.TextLog(f"{cmd.status}{reasons}", level=level))
            self._status = cmd.status
        if gate.latched and not self._latched:
            self.rec.log("gate/stops", rr.TextLog(f"controlled stop taken ({', '.join(cmd.reasons)})",
                                                  level=rr.TextLogLevel.ERROR))
        self._latched = gate.latched
        if stop is not None and stop is not self._standstill:
            self.rec.log("gate/stops", rr.TextLog(
                f"standstill after {stop.duration:.3f} s, {stop.max_distance:.4f} rad at most: {stop.reason}",
                level=rr.TextLogLevel.ERROR))
            self._standstill = stop

    def close(self) -> None:
        """Finish the file and give it its name."""
        self._send_series()
        self.rec.flush()
        self.rec.disconnect()
        os.replace(self._tmp, self.path)

    def discard(self) -> None:
        """Drop an unfinished recording (the episode did not complete)."""
        self.rec.disconnect()
        self._tmp.unlink(missing_ok=True)


@contextmanager
def rerun_recording(path: str | Path | None):
    """The hooks that record an episode into `path` (none for None): complete when the block ends,
    dropped when it raises."""
    if path is None:
        yield []
        return
    log = RerunLog(path)
    try:
        yield [log]
    except BaseException:
        log.discard()
        raise
    log.close()


def _blueprint(rr):
    """The viewer's default layout: the arm in 3D; the camera, the forcing and the gate beside it."""
    rrb = rr.blueprint
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(name="arm", origin="/", contents=["arm/**", "trash"],
                          overrides={"arm/lwr4plus/collision_geometries": rrb.EntityBehavior(visible=False)}),
        rrb.Vertical(
            rrb.Spatial2DView(name="camera", origin="camera/image"),
            rrb.Horizontal(*(rrb.TimeSeriesView(name=f"forcing {term}", origin=f"forcing/{term}") for term in TERMS)),
            rrb.TextLogView(name="safety gate", origin="gate"),
        )))
