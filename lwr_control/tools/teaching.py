"""Teaching: run scripted demonstrations in the simulator and fit the task-parameterized teacher.

A demonstration for a trash start T0 is the demonstrator's path, fitted as DMP forcing terms and
executed through IK and the safety gate into the simulated arm. What is recorded per tick is the
phase s, the forcing F and the trash's position as it is *at that tick*.

The task parameter T is the trash's current position, also while the blade pushes it: that is
what a camera sees in every frame, so the teacher's F(s, T) and a network trained on its images
answer the same question. During the push the trash moves with the blade along the line to the
dustpan, so (s, T) still tells the demonstrations apart; where a person moves the trash, T jumps
and the teacher answers with the motion of a demonstration started near the new place.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dmp import TaskParameterizedGMR
from perception.outputs import atomic_write, prepare_file

from ..config import SweepConfig
from ..episode import Stack
from ..episode.teacher_file import teacher_context
from ..world import Layout
from .parallel import map_on_stacks

DEMO_OBJECT = "marker"


@dataclass
class Demonstration:
    trash_start: np.ndarray   # (2,)
    s: np.ndarray             # (N,) phase per tick, at mid-tick (where F is sampled)
    F: np.ndarray             # (N, 3)
    trash: np.ndarray         # (N, 2) trash position per tick
    success: bool


def demo_starts(layout: Layout, per_side: int = 5, margin: float = 0.1) -> np.ndarray:
    """Trash starts on a per_side x per_side grid spanning the region, widened by `margin` of its size
    on every side so the teacher is not extrapolating at the region's edge."""
    if per_side < 2:
        raise ValueError(f"per_side must be at least 2, got {per_side}")
    rel = np.linspace(-margin, 1.0 + margin, per_side)
    return np.array([layout.region_point(a, b) for a in rel for b in rel])


def record_demonstration(stack: Stack, trash_start) -> Demonstration:
    """Execute the demonstration for `trash_start` in the simulator and record it."""
    trace = []
    summary = stack.run("demo", DEMO_OBJECT, trash_start,
                        on_tick=lambda obs, F: trace.append((obs.s, *F, *obs.trash_xy)))
    a = np.array(trace)
    return Demonstration(np.asarray(trash_start, dtype=float), a[:, 0], a[:, 1:4], a[:, 4:6],
                         bool(summary["success"]))


def fit_teacher(demos: list[Demonstration], n_components: int = 20, seed: int = 0,
                every: int = 5) -> TaskParameterizedGMR:
    """GMM over (s, Tx, Ty, F1, F2, F3) of the successful demonstrations, every `every`-th tick."""
    good = [d for d in demos if d.success]
    if len(good) < 3:
        raise ValueError(f"only {len(good)} of {len(demos)} demonstrations succeeded; need at least 3")
    teacher = TaskParameterizedGMR(n_components=n_components, seed=seed)
    return teacher.fit([d.s[::every] for d in good], [d.trash[::every] for d in good],
                       [d.F[::every] for d in good])


def teach(out: str | Path, config: SweepConfig = SweepConfig(video=False), per_side: int = 5,
          n_components: int = 20, seed: int = 0, workers: int = 2, progress=None, overwrite: bool = False) -> dict:
    """Record the demonstrations, fit the teacher, write it to `out` (atomically); a report.
    An existing `out` is refused before any demonstration, unless `overwrite`."""
    starts = demo_starts(config.scene, per_side)
    out = prepare_file(out, overwrite, suffix=".npz")
    demos = map_on_stacks(record_demonstration, list(starts), config, workers=workers, progress=progress)
    teacher = fit_teacher(demos, n_components=n_components, seed=seed)
    teacher.context = teacher_context(config)
    atomic_write(out, teacher.save)
    return {"teacher": str(out), "demonstrations": len(demos), "successful": sum(d.success for d in demos),
            "n_components": n_components, "seed": seed}
