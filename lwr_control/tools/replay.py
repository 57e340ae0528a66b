"""`lwr replay`: a recorded joint path played back through the safety gate into the simulator.

Accepts a recorded motion folder (data.txt at the camera rate, as in the thesis' layout) or the
log.csv of a run (every control tick; its commanded joint angles, which the gate made feasible,
rather than the measured ones, which carry the physics' jitter), or the log.csv.partial a crashed run
left, less the row it was cut in. The recorded joint angles are interpolated to the control
rate (cubic, so the target has a velocity to hand to the gate), the trash is placed where the
recording had it at the start, and the report gives how closely the simulated arm followed.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from perception.dataset import DatasetError, read_motion

from ..episode import Episode, Stack, Task
from ..limits import MAX_EPISODE_S
from ..policies import ZeroForcing
from ..world.trash import trash_spec


def load_joint_path(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(times (N,), joint angles (N, 7), trash start (2,), camera or log rate) of a recording."""
    path = Path(path)
    if path.is_dir():
        motion = read_motion(path, check_images=False)
        fps = float((motion.sidecar or {}).get("camera_fps", 30.0))
        q = motion.data[:, 1:8]
        if len(q) < 2:
            raise ValueError(f"{path / 'data.txt'}: fewer than two rows")
        if (len(q) - 1) / fps > MAX_EPISODE_S:
            raise ValueError(f"{path / 'motion.json'}: {len(q)} frames at camera_fps {fps:g} span more "
                             f"than {MAX_EPISODE_S:g} s")
        return np.arange(len(q)) / fps, q, motion.data[0, 10:12], fps
    if not path.is_file():
        raise ValueError(f"{path}: neither a recorded motion folder nor a log file")
    try:
        with open(path, newline="") as f:
            text = f.read()
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text log file") from None
    if path.name.endswith(".partial") and not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]   # a crashed run's log ends inside the row it was writing
    try:
        rows = _log_rows(path, csv.DictReader(io.StringIO(text, newline="")))
    except csv.Error:
        raise ValueError(f"{path}: not a text log file") from None
    if len(rows) < 2:
        raise ValueError(f"{path}: fewer than two rows")
    a = np.array(rows)
    return a[:, 0], a[:, 1:8], a[0, 8:10], 1.0 / float(np.median(np.diff(a[:, 0])))


def _log_rows(path: Path, reader: csv.DictReader) -> list[list[float]]:
    """The rows (t, q1_cmd..q7_cmd, trash_x, trash_y) of a run log; a bad one is named by its line."""
    needed = ["t"] + [f"q{i}_cmd" for i in range(1, 8)] + ["trash_x", "trash_y"]
    missing = [c for c in needed if c not in (reader.fieldnames or [])]
    if missing:
        raise ValueError(f"{path}: not a run log (missing columns {', '.join(missing)})")
    rows = []
    for row in reader:
        line = reader.line_num
        try:
            values = [float(row[c]) for c in needed]
        except (TypeError, ValueError):
            raise ValueError(f"{path}, line {line}: malformed row") from None
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"{path}, line {line}: non-finite value")
        t = values[0]
        if t < 0 or t > MAX_EPISODE_S:
            raise ValueError(f"{path}, line {line}: time {t:g} s outside 0..{MAX_EPISODE_S:g} s")
        if rows and t <= rows[-1][0]:
            raise ValueError(f"{path}, line {line}: time {t:g} s does not follow {rows[-1][0]:g} s "
                             "(the time column must increase)")
        rows.append(values)
    return rows


def _cubic(t_rec: np.ndarray, q_rec: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Catmull-Rom interpolation of q at times t, and its time derivative."""
    i = np.clip(np.searchsorted(t_rec, t, side="right") - 1, 0, len(t_rec) - 2)
    h = t_rec[i + 1] - t_rec[i]
    u = ((t - t_rec[i]) / h)[:, None]
    m = np.gradient(q_rec, t_rec, axis=0)
    p0, p1, m0, m1 = q_rec[i], q_rec[i + 1], m[i] * h[:, None], m[i + 1] * h[:, None]
    q = ((2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * m0 + (-2 * u**3 + 3 * u**2) * p1
         + (u**3 - u**2) * m1)
    dq = ((6 * u**2 - 6 * u) * p0 + (3 * u**2 - 4 * u + 1) * m0 + (-6 * u**2 + 6 * u) * p1
          + (3 * u**2 - 2 * u) * m1) / h[:, None]
    return q, dq


class ReplayTask(Task):
    """The recorded joint path as the gate's target, tick by tick, from rest at its first sample;
    its account is how closely the arm followed (joints and tool, at every next tick's reference)."""

    commands_joints = True

    def __init__(self, q_ref: np.ndarray, v_ref: np.ndarray, trash_start, tool_position):
        self.q_ref, self.v_ref = q_ref, v_ref
        self.trash_start = np.asarray(trash_start, dtype=float)
        self.tool_position = tool_position

    def initialize_episode(self, episode: Episode) -> None:
        episode.world.reset(episode.q_home, self.trash_start)
        self.errors, self.tool_errors = [], []

    def before_command(self, episode: Episode, q_target, v_target):
        if episode.k >= len(self.q_ref):   # a stop braking past the path's end (the gate holds its own)
            return self.q_ref[-1], np.zeros_like(self.v_ref[-1])
        return self.q_ref[episode.k], self.v_ref[episode.k]

    def after_step(self, episode: Episode, tick) -> None:
        k = tick.k
        if k + 1 < len(self.q_ref):  # the state reached at t[k+1] against the reference there
            self.errors.append(np.abs(episode.world.q - self.q_ref[k + 1]))
            self.tool_errors.append(np.linalg.norm(episode.world.tool_pose()[:3, 3] - self.tool_position(self.q_ref[k + 1])))

    def should_terminate(self, episode: Episode) -> bool:
        return False  # the path plays to its end; a stop holds the arm meanwhile

    def summary(self, episode: Episode) -> dict:
        errors, tool = np.array(self.errors), np.array(self.tool_errors)
        return {"joint_error_rad": {"max": float(errors.max()), "rms": float(np.sqrt(np.mean(errors ** 2)))},
                "tool_error_m": {"max": float(tool.max()), "rms": float(np.sqrt(np.mean(tool ** 2)))},
                "trash_in_dustpan": bool(episode.world.trash_in_dustpan())}


def replay(stack: Stack, path: str | Path, object_name: str = "marker", progress=None) -> dict:
    """Play the recording through the gate into the simulator; tracking errors of joints and tool."""
    try:
        t_rec, q_rec, trash_start, rate = load_joint_path(path)
    except DatasetError as exc:
        raise ValueError(str(exc)) from None
    r = trash_spec(object_name).footprint_radius()
    problem = stack.layout.start_problem(*trash_start, margin=r)
    if problem:
        raise ValueError(f"{path}: its trash start ({trash_start[0]:.3f}, {trash_start[1]:.3f}) m {problem}")
    dt = stack.config.control_dt
    t = t_rec[0] + np.arange(int(round((t_rec[-1] - t_rec[0]) / dt)) + 1) * dt
    if len(t) < 2:
        raise ValueError(f"{path}: the recording spans {t_rec[-1] - t_rec[0]:g} s, less than one control tick")
    if len(t) * dt > MAX_EPISODE_S:   # a tick per sample of t: one more than the span's
        raise ValueError(f"{path}: the recording spans {t_rec[-1] - t_rec[0]:g} s; a replay lasts at most "
                         f"{MAX_EPISODE_S - dt:.3f} s")
    try:
        gate = stack.gate_at(q_rec[0])
    except ValueError as exc:   # its first sample outside the joint limits, less the gate's margin
        raise ValueError(f"{path}: its first joint angles: {exc}") from None
    beyond = stack.ik.beyond_limits(q_rec)
    if beyond.any():   # no arm reaches them, so none was recorded there
        i = np.flatnonzero(beyond.any(axis=1))[0]
        joints = [int(j) for j in np.flatnonzero(beyond[i])]
        raise ValueError(f"{path}: its sample at {t_rec[i]:g} s puts joints {joints} outside the arm's limits")
    q_ref, v_ref = _cubic(t_rec, q_rec, t)
    task = ReplayTask(q_ref, v_ref, trash_start, stack.ik.position)
    config = replace(stack.config, duration=len(t) * dt)
    episode = Episode(stack.world(object_name), stack.ik, gate, ZeroForcing(), config, q_rec[0], task)
    summary = episode.run(progress)
    return {
        "recording": str(path), "samples": len(t_rec), "recording_rate_hz": rate, "duration_s": float(t[-1] - t[0]),
        **{k: summary[k] for k in ("joint_error_rad", "tool_error_m", "statuses", "stop_reason", "trash_in_dustpan")},
    }
